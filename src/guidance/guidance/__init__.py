"""Haptic guidance: active and passive force fields, saturation, watchdog, passivity control."""

from guidance.fields import CentringField, GuidanceField
from guidance.passivity import PassivityObserver
from guidance.safety import ForceLimiter

__all__ = ['CentringField', 'ForceLimiter', 'GuidanceField', 'PassivityObserver']
