"""Tests of the hepsmooth command line."""
