"""What decides: `SuccessClassifier` (classifier.py), `ModelEnsemble` (ensemble.py), their streams, and `load`
(loading.py), which opens either from its folder.

The public import paths are `tasksuccess.classifier` and `tasksuccess.ensemble` (and `tasksuccess` itself);
modules inside the package import from here, below them.
"""
