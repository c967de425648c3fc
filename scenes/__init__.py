"""Shipped scene files, installed as the package data ``tidemmps.scenes``."""
