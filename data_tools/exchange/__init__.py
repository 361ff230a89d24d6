"""Importers and exporters: OMAR's datasets in, Minari datasets out."""
