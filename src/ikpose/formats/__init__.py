"""Text <-> core: ASF (and its compilation into a skeleton), AMC, BVH, the bundled resources
and the shared text I/O (typed parse errors, atomic writes, strict JSON)."""
