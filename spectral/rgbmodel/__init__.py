"""The RGB model's inputs: lights, surfaces and optics projected to three channels, and
the spectra of what the user gave as RGB; the only place they are made (:mod:`.inputs`,
:mod:`.specular`)."""

from .inputs import prepare

__all__ = ["prepare"]
