"""The application: the ``laelaps`` command line, result folders, plots (composition root).

``laelaps`` may import every other package; importing it imports none of them, so the
command line starts fast and each subcommand loads only what it uses.
"""

__all__ = ["__version__"]

__version__ = "0.1.0"
