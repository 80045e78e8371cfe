"""Sphinx helpers of the hopperflow documentation."""
