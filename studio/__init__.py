"""Odoriko Studio: a viser web app around `odoriko_core.pipeline`."""
