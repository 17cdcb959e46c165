"""Simulations over time: pedestrians walking, cameras tracking them with hand-off."""
