"""The error of input files, in a leaf module: the parsers of every section (scenario.py, plants/spec.py,
campaign/) raise it without importing one another."""


class ScenarioError(ValueError):
    """A scenario file that cannot be run, with a message a user can act on."""
