"""The command line: ``train.py`` / ``sj-gym-train`` and ``evaluate.py`` / ``sj-gym-evaluate``
(:mod:`~agents.cli.commands`)."""
