"""Experiments: the commands' work: any policy scored under the shifts, the suites, the demo."""
