"""Generating datasets of a known quality by rolling out the shipped behaviour policies."""
