"""Camera calibration with a ChArUco board: the board's print (``board``), judging and keeping
views (``views``), OpenCV's calibration and its quality gate (``solve``), the OpenCV and ROS
files it writes (``files``), and ``lander calibrate`` (``command``).

Offline tooling: nothing here runs in flight; the files it writes are what
``camera.calibration_file`` loads.
"""
