"""What every layer may use and which knows nothing of models or data formats: errors, registries, option fields,
safe outputs, preprocessing, hardware, metrics, progress, the version and the training record."""
