"""Estimation: where the pad is and how it moves, from detections and the vehicle's own motion."""
