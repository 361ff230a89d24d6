"""Behaviour policies: the MATD3 trainer, its levels of quality, and the shipped policies."""
