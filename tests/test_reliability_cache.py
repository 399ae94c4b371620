"""Numba's disk cache (``NUMBA_CACHE_DIR``) cut short, emptied, garbled or on a
full disk: the command still works (the kernels compile), says so in one line, and the next run
reads a good cache again; an empty cache says "compiling" on a terminal. Each run is a fresh
``ikpose fk`` (only the FK kernels: about ten seconds of compiling) in a cache folder of its own."""

from __future__ import annotations

import os
import pty
import subprocess
import sys

import pytest

from conftest import SRC


def fk(cache, default_asf, *, tty: bool = False, extra_env=None):
    # the JIT's cache is what these tests break (the ahead-of-time kernels would skip it)
    env = dict(os.environ, PYTHONPATH=str(SRC), NUMBA_CACHE_DIR=str(cache), IKPOSE_AOT="0", **(extra_env or {}))
    argv = [sys.executable, "-m", "ikpose", "fk", str(default_asf), "--json"]
    if not tty:
        return subprocess.run(argv, capture_output=True, text=True, env=env, timeout=600)
    leader, follower = pty.openpty()  # stderr a terminal, as a user's
    try:
        p = subprocess.run(argv, stdout=subprocess.PIPE, stderr=follower, env=env, timeout=600)
        os.close(follower)
        follower = -1
        chunks = []
        while True:
            try:
                data = os.read(leader, 65536)
            except OSError:  # the terminal closed
                break
            if not data:
                break
            chunks.append(data)
        return subprocess.CompletedProcess(argv, p.returncode, p.stdout.decode(), b"".join(chunks).decode())
    finally:
        if follower >= 0:
            os.close(follower)
        os.close(leader)


def cache_files(cache, suffix):
    return sorted(cache.rglob(f"*{suffix}"))


def test_a_cut_short_or_garbled_cache_compiles_and_says_so_in_one_line(tmp_path, default_asf):
    cache = tmp_path / "cache"
    first = fk(cache, default_asf, tty=True)
    assert first.returncode == 0, first.stderr[-2000:]
    assert "compiling" in first.stderr  # an empty cache: said on a terminal
    assert cache_files(cache, ".nbi"), "numba wrote no cache"
    for f in cache_files(cache, ".nbi"):
        f.write_bytes(f.read_bytes()[:10])  # an index cut short
    cut = fk(cache, default_asf)
    assert cut.returncode == 0, cut.stderr[-2000:]
    assert cut.stdout == first.stdout
    lines = cut.stderr.strip().splitlines()
    assert len(lines) == 1 and "unreadable" in lines[0] and "Traceback" not in cut.stderr, cut.stderr[-2000:]
    again = fk(cache, default_asf)  # the compiled kernels were saved over the bad entries
    assert again.returncode == 0 and again.stderr == "", again.stderr[-2000:]
    for f in cache_files(cache, ".nbc"):
        f.write_bytes(b"\x80garbage" * 10)  # data files garbled
    garbled = fk(cache, default_asf)
    assert garbled.returncode == 0 and garbled.stdout == first.stdout, garbled.stderr[-2000:]
    assert len(garbled.stderr.strip().splitlines()) == 1 and "unreadable" in garbled.stderr


def test_a_cache_on_a_full_disk_runs_compiled_in_memory(full_disk, default_asf):
    if not full_disk.mounted:
        pytest.skip("needs a real full disk (a tmpfs mount, root): a file-size limit stops the command itself")
    r = fk(full_disk.dir / "cache", default_asf)
    assert r.returncode == 0, r.stderr[-2000:]
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot write numba's cache" in lines[0], r.stderr[-2000:]
