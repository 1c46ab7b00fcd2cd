"""Simulated Phantom Omni with human hand models, workspace mapping, bag recording, replay and demo import."""
