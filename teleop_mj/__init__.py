"""teleop_mj: a MuJoCo-backed testbed for bilateral haptic teleoperation."""

__version__ = "0.1.0"
