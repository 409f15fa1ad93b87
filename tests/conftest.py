"""Shared test set-up: makes ``tests/reference.py`` and ``tests/scenarios.py`` importable from every folder."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
