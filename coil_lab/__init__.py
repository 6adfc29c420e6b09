"""COIL Lab."""
