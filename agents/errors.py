"""The library's one error for bad input, raised where the input enters (a flag, a config, a file, a spec, an argument
of a public function).

Its message names the field, the expected and the actual value. The command line (:func:`agents.cli.commands.run_cli`)
reports it as one ``error: ...`` line with exit status 2; a Python caller catches it as the ``ValueError`` it is.
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad input: the message names the field, the expected and the actual value."""
