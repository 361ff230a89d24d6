"""The HDF5 dataset format: its schema, errors, low-level reads and checks, the episode
table, the metadata, and the reader and writer of files."""
