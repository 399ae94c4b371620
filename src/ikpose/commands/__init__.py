"""Sub-commands of the ``ikpose`` CLI, one module each (see ``ikpose.cli``)."""
