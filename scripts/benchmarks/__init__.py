"""The benchmark suites behind ``scripts/bench.py`` (one module per suite, ``common`` shared).

Each suite module has ``main(argv) -> int`` taking ``--quick`` (a smoke run in seconds) and
``--json FILE`` (its numbers, written there); it prints its Markdown tables on stdout.
"""
