"""``python -m bangbang``: the same as the ``bangbang`` command."""

from .cli import run

run()
