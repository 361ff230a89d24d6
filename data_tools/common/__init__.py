"""Suite-wide utilities the data and agent packages share: atomic writes, SHA-256 digests,
command-line option types, config checks and arguments, tensor files, terminal text and the
ensemble networks."""
