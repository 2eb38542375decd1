"""Figures and animations of recorded missions (matplotlib, loaded on use)."""
