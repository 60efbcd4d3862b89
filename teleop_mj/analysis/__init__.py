"""Stability and design analysis of the teleoperation schemes."""
