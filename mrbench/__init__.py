"""mrbench: benchmark harness for semi-supervised haptic material recognition."""
__version__ = "0.1.0"
