"""Analysis: comparing renders, photometry and plots."""
