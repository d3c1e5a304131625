"""Pieces every layer may use: argument checks, errors, plane geometry, array helpers."""
