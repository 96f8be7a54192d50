"""Rendering: the direct-lighting integrator, the Phong sum and the film (spectra to colour)."""
