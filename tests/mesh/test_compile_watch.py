"""hepsmooth.mesh.warmup.watch_compiles: numba's compilations, not its cache loads."""

from __future__ import annotations

import numba

from hepsmooth.mesh.warmup import watch_compiles


def test_every_compilation_is_seen_until_the_watch_stops():
    seen = []
    stop = watch_compiles(lambda: seen.append("start"), lambda: seen.append("end"))
    try:
        assert numba.njit(lambda x: x + 1)(1) == 2  # never compiled before: a cache miss
        assert seen[0] == "start" and seen[-1] == "end" and seen.count("start") >= 1
        count = len(seen)
        f = numba.njit(lambda x: x * 2)
        assert f(1) == 2 and len(seen) > count
        count = len(seen)
        assert f(3) == 6 and len(seen) == count  # compiled already: nothing to see
    finally:
        stop()
    assert numba.njit(lambda x: x - 1)(1) == 0 and len(seen) == count


def test_an_exception_of_the_callback_stops_the_compilation():
    class Stop(Exception):
        pass

    def refuse():
        raise Stop

    stop = watch_compiles(refuse)
    try:
        try:
            numba.njit(lambda x: x + 3)(1)
        except Stop:
            pass
        else:
            raise AssertionError("the callback's exception was swallowed")
    finally:
        stop()
