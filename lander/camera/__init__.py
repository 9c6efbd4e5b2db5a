"""The camera port: frame sources (OpenCV device, GStreamer, video file, simulated) and capture."""
