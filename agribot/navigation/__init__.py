"""Localisation, geodesy and path tracking."""
