"""Runway roughness: PSD models, track coherence, profile synthesis, I/O, estimation and fitting."""
