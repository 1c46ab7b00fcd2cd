"""Simulated Phantom Omni, human hand models, workspace mapping, bag record/replay, demo import."""
