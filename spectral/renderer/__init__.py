"""Rendering: the render skeleton (:mod:`.render`), the per-channel tables (:mod:`.tables`),
the ray utilities (:mod:`.raycast`), the Phong equation and BSDF, the integrators (direct,
whitted, path) with their compiled kernels, the sampler, the film and progressive passes."""
