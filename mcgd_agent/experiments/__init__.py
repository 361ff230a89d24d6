"""Experiments: any policy scored under the shifts, the reproduction suite and the demo."""
