"""Turning results into pictures, tables and reports."""
