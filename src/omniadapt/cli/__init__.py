"""Command line: ``omniadapt``."""
