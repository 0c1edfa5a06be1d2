"""Tests of the repository tools (``python -m pytest tools``)."""
