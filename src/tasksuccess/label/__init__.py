"""The hand work around a reward model: a local labelling page for recordings, and overlay videos."""
