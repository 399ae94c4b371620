"""The benchmark suites behind ``scripts/bench.py`` (one module per suite, ``common`` shared).

Each suite module has ``main(argv) -> int`` taking ``--quick`` and ``--json``: with ``--json``
it prints one JSON object on stdout and its Markdown tables on stderr, as ``bench.py`` expects.
"""
