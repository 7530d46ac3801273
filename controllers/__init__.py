"""Lateral control laws, independent of SUMO."""
