"""Colorimetry: CIE observers, colour spaces, projection to XYZ and RGB, upsampling, ΔE."""
