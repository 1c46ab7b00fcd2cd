"""Passive and active haptic guidance force fields with saturation, watchdog and passivity observer."""
