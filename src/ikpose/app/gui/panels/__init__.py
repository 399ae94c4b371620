"""One free function per panel."""
