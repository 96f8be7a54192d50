"""The RGB model's inputs: lights, surfaces and optics projected to three channels."""
