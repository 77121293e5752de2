"""Builders the tests share: small demos and frames, image bytes, videos, datasets on disk, tiny classifiers.

Imported as `helpers.<topic>`: pytest puts tests/ on sys.path for the root conftest.py (tests/ is no package),
in every xdist worker too. Fixtures stay in conftest.py; what they build comes from here.
"""
