"""Gait analysis (placeholder)."""
