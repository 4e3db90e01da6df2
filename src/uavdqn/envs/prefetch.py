"""Random cities and routes built ahead of the resets, in worker processes (``city_workers``).

A reset of ``RandomCity-v0`` builds a city: its layout, its route, the route's check and the
start of its cost-to-go field, most of it Python that holds the GIL, so threads do not run
two at once; a reset of a fixed city with ``route="random"`` draws and checks a route and starts
its field. A :class:`CityPrefetcher` builds them in other processes instead, ahead of time,
without changing a single draw:

- slot i's next city is drawn from the slot's own generator, starting where the slot's last
  reset left it. Right after a reset the prefetcher sends that generator's state to a worker,
  which builds the city with the reset's own function (:func:`build`)
  and sends back the city, with what it derived, and the generator's state after the draw;
- at the slot's next reset the city is taken only if the slot's generator is still in the state
  that was sent: nothing drew from it since (kinematic flight and exact sensors draw nothing;
  gusts and sensor noise do, so ``city_workers`` is refused with them). The reset then moves
  the generator on to the state after the draw and goes on as if it had built the city
  itself. Otherwise, or when the worker has not finished, the reset builds the city itself.

A route of a fixed city travels without what it shares with the city (its buildings, trees and
compiled geometry, :meth:`City.route_shared`): pickle's persistent ids name them, and the
receiving process puts its own in their place, so the route is one of its city's routes as if
drawn there.

Until another job waits, a worker also closes every corner of the new city's start in its
cost-to-go field (:func:`_spare`): a lookup stops once no open corner can lower its cost, so
the field arrives thin, and the corners are what the episode's first lookups may need.

So the episodes are those of an env without workers, bit for bit (``tests/test_prefetch.py``);
only the time a reset takes changes. The workers are plain Python interpreters (:func:`serve`)
talking over two pipes (no ``fork``, no re-import of the user's ``__main__``); they exit when
the env is closed or collected, or when this process ends.
"""

from __future__ import annotations

import collections
import contextlib
import copyreg
import dataclasses
import io
import os
import pickle
import subprocess
import sys
import threading
import time
import warnings
import weakref
from collections.abc import Callable
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np

from uavdqn.world.city import City, packed_reduction
from uavdqn.world.generator import CitySpec, generate_city, place_route
from uavdqn.world.planner import cost_to_go


def build_city(difficulty: str, uav_radius: float, path_progress: bool,
               rng: np.random.Generator) -> City:
    """A slot's next random city of ``difficulty``, drawn from ``rng``, with its cost-to-go
    field expanded as far as the start when the rewards follow it (``path_progress``): what a
    reset of a random-city env builds, in the process that resets or in a worker."""
    city = generate_city(difficulty, seed=rng, name=difficulty)
    if path_progress:
        cost_to_go(city, uav_radius)(np.asarray(city.start.position))
    return city


def build_route(base: City, spec: CitySpec, uav_radius: float, path_progress: bool,
                rng: np.random.Generator) -> City | None:
    """A slot's next random route in the fixed city ``base`` (None when ``spec``'s tries all
    failed), drawn from ``rng``, its field expanded as far as the start when the rewards follow
    it (``path_progress``): what a reset of a fixed city's random routes builds."""
    city = place_route(base, spec, rng, many=True)
    if city is not None and path_progress:
        cost_to_go(city, uav_radius)(np.asarray(city.start.position))
    return city


#: What a worker builds: ``("city", difficulty, uav_radius, path_progress)`` or
#: ``("route", base city, route spec, uav_radius, path_progress)``.
Builder = tuple


def build(builder: Builder, rng: np.random.Generator) -> City | None:
    """What ``builder`` says, drawn from ``rng``: the one function a reset and a worker run."""
    if builder[0] == "city":
        return build_city(*builder[1:], rng)
    return build_route(*builder[1:], rng)


def _spare(builder: Builder, city: City, busy: Callable[[], bool]) -> None:
    """What a worker does for a city it built until another job waits (``busy``): when the
    rewards follow the cost-to-go field, it closes every free corner of the start
    (:meth:`~uavdqn.world.planner.CostToGo.close_around`, corner by corner), so that the
    episode's first lookups, in the process that resets, expand less. No cost changes, only
    where it is computed."""
    *_, uav_radius, path_progress = builder
    if path_progress:
        cost_to_go(city, uav_radius).close_around(np.asarray(city.start.position), busy)


def _base_of(builder: Builder) -> City | None:
    """The fixed city whose routes ``builder`` draws (None for new cities)."""
    return builder[1] if builder[0] == "route" else None


class _SharedPickler(pickle.Pickler):
    """Pickles a route of ``base`` with what it shares with ``base`` named, not copied."""

    def __init__(self, file: io.BytesIO, base: City) -> None:
        super().__init__(file, protocol=pickle.HIGHEST_PROTOCOL)
        self._names = {id(v): k for k, v in base.route_shared().items()}

    def persistent_id(self, obj: Any) -> tuple | None:
        """pickle's hook: the name of a shared part, None for the rest."""
        return self._names.get(id(obj))


class _SharedUnpickler(pickle.Unpickler):
    """Unpickles a route of an equal city, putting ``base``'s own shared parts in place; a part
    ``base`` has not derived yet raises KeyError."""

    def __init__(self, file: io.BytesIO, base: City) -> None:
        super().__init__(file)
        self._parts = base.route_shared()

    def persistent_load(self, pid: Any) -> Any:
        """pickle's hook: this process's part of that name."""
        return self._parts[tuple(pid)]


#: A new city travels packed (:func:`~uavdqn.world.city.packed_reduction`).
_PACKED = {**copyreg.dispatch_table, City: packed_reduction}


def _dumps(obj: Any, base: City | None) -> bytes:
    buf = io.BytesIO()
    if base is None:  # a new city shares nothing: pickle's C path, with a hook for cities only
        pickler = pickle.Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL)
        pickler.dispatch_table = _PACKED
        pickler.dump(obj)
    else:
        _SharedPickler(buf, base).dump(obj)
    return buf.getvalue()


def _loads(data: bytes, base: City | None) -> Any:
    if base is None:
        return pickle.loads(data)
    return _SharedUnpickler(io.BytesIO(data), base).load()


def _widen(fd: int) -> None:
    """Let pipe ``fd`` hold a whole city (Linux; elsewhere, or where refused, it stays as it
    is). A worker writing into a full pipe waits for this process's receiving thread, which
    needs the GIL for each chunk it reads: with room for a city, the worker goes on building."""
    with contextlib.suppress(ImportError, AttributeError, OSError):
        import fcntl  # (not on Windows, which starts no workers)

        fcntl.fcntl(fd, fcntl.F_SETPIPE_SZ, 1 << 20)


class _Worker:
    """One worker process, its two pipes and the thread that receives its cities."""

    def __init__(self, builder: Builder) -> None:
        jobs_r, jobs_w = os.pipe()
        results_r, results_w = os.pipe()
        _widen(results_w)
        # the worker imports this very package (a checkout on sys.path, a baseline's src)
        here = str(Path(__file__).resolve().parents[2])
        path = os.pathsep.join(p for p in (here, os.environ.get("PYTHONPATH")) if p)
        env = {**os.environ, "PYTHONPATH": path, "NUMBA_NUM_THREADS": "1",
               "OMP_NUM_THREADS": "1"}
        self.process = subprocess.Popen(
            [sys.executable, "-c", "from uavdqn.envs.prefetch import serve; serve()",
             str(jobs_r), str(results_w)],
            pass_fds=(jobs_r, results_w), env=env, stdin=subprocess.DEVNULL)
        os.close(jobs_r)
        os.close(results_w)
        self.jobs = Connection(jobs_w, readable=False)
        self.results = Connection(results_r, writable=False)
        self.jobs.send(builder)
        self._lock = threading.Lock()
        self._ready: dict[int, bytes] = {}
        self._dropped: set[int] = set()
        self.outstanding: set[int] = set()  # sent, neither answered nor cancelled
        threading.Thread(target=self._receive, daemon=True, name="uavdqn-city-rx").start()

    def _receive(self) -> None:
        try:
            while True:
                job = int.from_bytes(self.results.recv_bytes(), "little")
                data = self.results.recv_bytes()
                with self._lock:
                    self.outstanding.discard(job)
                    if job in self._dropped:
                        self._dropped.discard(job)
                    else:
                        self._ready[job] = data
        except (EOFError, OSError):
            return

    def submit(self, job: int, state: dict[str, Any]) -> None:
        with self._lock:
            self.outstanding.add(job)
        self.jobs.send(("build", job, state))

    def take(self, job: int) -> bytes | None:
        """The finished city of ``job`` (its pickled bytes), or None if it is not finished:
        then the job is cancelled and its answer, should it come, thrown away."""
        with self._lock:
            data = self._ready.pop(job, None)
            if data is None:
                self._dropped.add(job)
                self.outstanding.discard(job)
        if data is None:
            self.jobs.send(("cancel", job))
        return data


def _shutdown(workers: list[_Worker]) -> None:
    for w in workers:
        with contextlib.suppress(OSError):
            w.jobs.close()  # the worker reads the end of its jobs and exits
    for w in workers:
        try:
            w.process.wait(timeout=2.0)
        except subprocess.TimeoutExpired:
            w.process.kill()
        w.results.close()


class CityPrefetcher:
    """Cities (or routes of one city) built ahead of the resets by ``workers`` processes.

    ``builder`` says what: ``("city", difficulty, uav_radius, path_progress)`` for random cities
    (:func:`build_city`), ``("route", city, route spec, uav_radius, path_progress)`` for a fixed
    city's random routes (:func:`build_route`). :meth:`submit` after a slot's reset,
    :meth:`take` at its next one. ``hits`` and ``misses`` count the resets that took a finished
    city and those that had to build one.
    """

    def __init__(self, workers: int, builder: Builder) -> None:
        self._base = _base_of(builder)
        if self._base is not None:  # the worker derives its own geometry: send the city bare
            builder = (builder[0], dataclasses.replace(self._base), *builder[2:])
        self._workers: list[_Worker] = []
        try:
            for _ in range(workers):
                self._workers.append(_Worker(builder))
        except (OSError, ValueError) as exc:  # no interpreter, or no pass_fds (Windows):
            # every reset builds its own city
            warnings.warn(f"city_workers: could not start a worker ({exc}); the resets build "
                          "their cities themselves", RuntimeWarning, stacklevel=2)
            _shutdown(self._workers)
            self._workers = []
        self._pending: dict[int, tuple[int, dict[str, Any], _Worker]] = {}
        self._next_job = 0
        self._pid = os.getpid()
        self.hits = 0
        self.misses = 0
        self._finalizer = weakref.finalize(self, _shutdown, self._workers)

    def _usable(self) -> bool:
        # in a child forked from this process the pipes are the parent's: build in place
        return bool(self._workers) and self._finalizer.alive and os.getpid() == self._pid

    def submit(self, slot: int, rng: np.random.Generator) -> None:
        """Start building slot ``slot``'s next city from ``rng``'s present state."""
        if not self._usable():
            return
        self.discard(slot)
        job, self._next_job = self._next_job, self._next_job + 1
        worker = self._workers[job % len(self._workers)]
        state = rng.bit_generator.state
        worker.submit(job, state)
        self._pending[slot] = (job, state, worker)

    def take(self, slot: int, rng: np.random.Generator) -> City | None:
        """Slot ``slot``'s next city if it was built from ``rng``'s present state and is
        finished (``rng`` then moves on past the city's draws), else None."""
        entry = self._pending.pop(slot, None)
        if entry is None or not self._usable():
            return None
        job, state, worker = entry
        data = worker.take(job)
        if not data or rng.bit_generator.state != state:  # unfinished, failed or drawn from
            self.misses += 1
            return None
        try:
            city, after = _loads(data, self._base)
        except KeyError:  # a part of the city this process has not derived yet
            self.misses += 1
            return None
        rng.bit_generator.state = after
        self.hits += 1
        return city

    def wait(self, timeout: float = 30.0) -> bool:
        """Block until every city in progress is finished (for tests, or before timing);
        False if ``timeout`` seconds passed first or a worker has died."""
        end = time.monotonic() + timeout
        while any(w.outstanding for w in self._workers):
            if time.monotonic() > end or any(w.process.poll() is not None
                                             for w in self._workers):
                return False
            time.sleep(0.001)
        return True

    def discard(self, slot: int) -> None:
        """Forget slot ``slot``'s city in progress (its generator was re-seeded)."""
        entry = self._pending.pop(slot, None)
        if entry is not None:
            entry[2].take(entry[0])

    def close(self) -> None:
        """Stop the workers (also done when the prefetcher is collected)."""
        self._pending.clear()
        self._finalizer()


def serve() -> None:
    """A worker's loop (its pipes' descriptors in ``sys.argv``): build the cities asked for,
    oldest first, skipping cancelled ones, until the jobs' pipe closes."""
    jobs = Connection(int(sys.argv[1]), writable=False)
    results = Connection(int(sys.argv[2]), readable=False)
    builder = jobs.recv()
    base = _base_of(builder)
    queue: collections.OrderedDict[int, dict[str, Any]] = collections.OrderedDict()
    while True:
        try:
            while not queue or jobs.poll():
                kind, job, *state = jobs.recv()
                if kind == "build":
                    queue[job] = state[0]
                else:
                    queue.pop(job, None)
        except (EOFError, OSError):
            return
        job, state = queue.popitem(last=False)
        rng = np.random.Generator(getattr(np.random, state["bit_generator"])())
        rng.bit_generator.state = state
        try:
            city = build(builder, rng)
            if city is not None:
                _spare(builder, city, jobs.poll)
            data = b"" if city is None else _dumps((city, rng.bit_generator.state), base)
        except Exception:  # the reset builds it itself and reports the error
            data = b""
        try:
            results.send_bytes(job.to_bytes(8, "little"))
            results.send_bytes(data)
        except OSError:
            return

