"""uqbrake."""
