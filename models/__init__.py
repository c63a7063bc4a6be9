"""MJCF models of armswing-mj, installed as the package data ``armswing_mj.models``."""
