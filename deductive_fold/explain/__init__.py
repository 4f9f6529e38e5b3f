"""The narrator's phrasebook: fluent names, units, directions, verbs and sentence
templates, as data (JSON), editable without touching code. ``explain/`` at the top of the
repository links here."""
