"""Task definitions that hand the suite's environments to other libraries' training loops."""
