"""Pictures and reports (issue 16)."""
