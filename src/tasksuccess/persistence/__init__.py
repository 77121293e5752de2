"""A classifier's folder on disk: written completely or not at all, and checked field by field when read back."""
