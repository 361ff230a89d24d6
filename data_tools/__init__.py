"""Offline datasets: the HDF5 format, generation from behaviour policies, and loading."""
