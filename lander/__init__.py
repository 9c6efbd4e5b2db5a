"""lander: vision-based autonomous landing of a multicopter on a (moving) ground robot."""

__version__ = "0.1.0"
