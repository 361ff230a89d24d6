"""Loading a dataset file: the checked dataset object, its batches, windows and PyTorch views,
its fit to an environment, whole-file validation, replay and the dataset card."""
