"""sa_arm: shared autonomy for robot teleoperation."""

__version__ = "0.1.0"
