"""Files: safe reading and atomic output, EXR, PNG, vertex lists and a render's outputs."""
