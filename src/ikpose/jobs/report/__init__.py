"""The comparison report of ``ikpose compare``: :mod:`.experiments` runs every method on the
same problems (numbers only), :mod:`.figures` and :mod:`.pictures` draw them, :mod:`.document`
writes ``report.md``, ``report.html`` and ``results.json``."""
