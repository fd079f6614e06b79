"""Example fusebench plugin package (see docs/plugins.md of fusebench)."""
