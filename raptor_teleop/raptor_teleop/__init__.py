"""Joystick reading, smooth dead zone, joy-to-twist mapping, scripted joystick, keyboard teleop."""
