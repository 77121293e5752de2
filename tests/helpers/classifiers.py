"""Tiny classifiers built without training."""

from __future__ import annotations

from tasksuccess.classifier import SuccessClassifier
from tasksuccess.core.preprocessing import Preprocessing
from tasksuccess.models import model_spec


def untrained_classifier(name: str, image_size: int = 64, members: int = 1, precision: str = "auto",
                         **options) -> SuccessClassifier:
    """`members` untrained networks of model `name` (its config with these options): enough to see what is built,
    refused, streamed and scored, with no training."""
    spec = model_spec(name)
    config = spec.make_config(image_size=image_size, **options)
    return SuccessClassifier([spec.build(config) for _ in range(members)], name, Preprocessing(image_size),
                             model_config=config, precision=precision)
