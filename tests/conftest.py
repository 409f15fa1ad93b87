"""Shared test set-up: makes ``tests/reference.py`` importable as ``reference`` from every folder."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
