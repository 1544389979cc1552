"""elevator-sway: horizontal vibration of a high-speed elevator under building sway."""
