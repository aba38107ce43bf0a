"""Exact single- and double-fault diagnosis by parallel-fault simulation (weak fault model).

Applies to an acyclic gate network whose primary inputs are all observed, so
the all-normal prediction is unique.  Let W be the observed nets whose value
differs from the prediction.

* D = {} is a diagnosis iff W is empty.
* Single faults: {g} is a diagnosis iff flipping g's output reproduces every
  observation (its function's value gives the prediction, which fails).  Only
  gates whose fan-out reaches every net of W can (a wrong net that g cannot
  reach keeps its predicted value); one simulation lane per such gate.
* Double faults, when no single fault exists: {a, b} is a diagnosis iff
  inverting both outputs reproduces every observation (either gate at its
  function's value would leave a single-fault diagnosis, and there is none;
  in general, at minimum cardinality every faulty gate outputs the negation
  of its function, so a minimum-cardinality diagnosis has exactly one model,
  its flip simulation).  Every wrong net is reached by a or b, so one of
  them, call it a, lies in the fan-in cone of w*, the wrong net with the
  smallest cone; and b must reach every wrong net that a does not.  One lane
  per unordered pair that passes these tests, in as few wide simulations as
  the lane limit allows.

This is the classic parallel-fault simulation of test generation (Seshu 1965;
Abramovici, Breuer and Friedman, "Digital Systems Testing and Testable Design",
ch. 5), used here as an exact diagnosis step.  Python integers are the bit
vectors: one pass over the gates costs a few big-integer operations per gate,
whatever the number of lanes.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from typing import Callable, Iterator, Mapping, Sequence

import numpy as np

from mbd.circuits.netlist import Circuit, Step
from mbd.logic.groups import Product

__all__ = ["FaultSimulator", "FaultContext", "Checks", "PAIR_LANE_BUDGET", "SWAP_LANE_BATCH"]

#: The observed driven nets and their values: (atom, value) pairs.
Checks = Sequence[tuple[int, bool]]

#: Lanes per wide simulation, at most: small enough that one pass stays well under the
#: 50 ms a deadline may be overshot.
_LANE_LIMIT = 1 << 16
#: Lane-gate evaluations per pass, at most (about 10 ms of CPU time): the largest ISCAS
#: circuits get fewer lanes per pass (c6288: 27,776), a pass being one step no deadline
#: can interrupt.
_PASS_BUDGET = 1 << 26
#: Grid blocks per pass: a gate that is a column of many blocks costs a shift per block.
_BLOCKS_PER_PASS = 16
#: Above this many lanes in all, two-gate diagnosis is left to SAT (measured crossover).
PAIR_LANE_BUDGET = 1 << 22
#: Lanes per simulation when trying swaps.
SWAP_LANE_BATCH = 1 << 14


def _mask(lanes: list[int], width: int) -> int:
    """The integer with exactly these bits set, in time linear in ``width``."""
    bitmap = bytearray((width + 8) // 8)
    for lane in lanes:
        bitmap[lane >> 3] |= 1 << (lane & 7)
    return int.from_bytes(bitmap, "little")


def _lanes_set(word: int) -> set[int]:
    """The positions of the set bits of ``word``, in time linear in its length."""
    text = bin(word)[:1:-1]
    out: set[int] = set()
    position = text.find("1")
    while position >= 0:
        out.add(position)
        position = text.find("1", position + 1)
    return out


def _lane_masks(words: list[int], width: int) -> list[int]:
    """Transpose: bit i of ``words[p]`` becomes bit p of the i-th result, for i < ``width``.

    ``words`` are lane words, one per observed net (a mismatch per lane); the
    result is, per lane, the mask of the nets that mismatch in it.  Done with
    numpy's bit packing, in time linear in the bits, not per lane and net.
    """
    count = (width + 7) // 8
    if not words:
        return [0] * width
    rows = np.frombuffer(b"".join(w.to_bytes(count, "little") for w in words), dtype=np.uint8)
    bits = np.unpackbits(rows.reshape(len(words), count), axis=1, bitorder="little")[:, :width]
    stride = -(-len(words) // 64) * 8  # bytes per lane, whole 64-bit words
    packed = np.zeros((width, stride), dtype=np.uint8)
    packed[:, : (len(words) + 7) // 8] = np.packbits(bits.T, axis=1, bitorder="little")
    lanes = packed.view("<u8")
    if lanes.shape[1] == 1:
        return [int(v) for v in lanes[:, 0].tolist()]
    columns = [lanes[:, k].tolist() for k in range(lanes.shape[1])]
    return [sum(int(v) << (64 * k) for k, v in enumerate(vals)) for vals in zip(*columns)]


@dataclass
class FaultContext:
    """One scenario prepared for simulation (:meth:`FaultSimulator.prepare`): its checks,
    inputs, what each component can reach and which checks are wrong."""

    checks: list[tuple[int, bool]]
    inputs: dict[int, int]
    reach: dict[int, int]  # component -> mask over the positions of checks
    wrong: int  # mask over the positions of checks
    base: frozenset[int] = frozenset()  # components inverted in every lane


class FaultSimulator:
    """Single- and double-fault diagnosis of one circuit by bit-parallel simulation."""

    def __init__(self, circuit: Circuit) -> None:
        self.circuit = circuit
        self._reach_cache: dict[tuple[int, ...], dict[int, int]] = {}
        self._region_cache: dict[tuple[object, ...], dict[int, int]] = {}
        self.simulations = 0
        self.lanes = 0
        #: Lanes per wide pass for this circuit (see _PASS_BUDGET).
        self.lane_limit = max(1 << 12, min(_LANE_LIMIT, _PASS_BUDGET // max(1, len(circuit.order))))

    def _reach(self, atoms: tuple[int, ...]) -> dict[int, int]:
        cached = self._reach_cache.get(atoms)
        if cached is not None:
            return cached
        position = {atom: i for i, atom in enumerate(atoms)}
        reach: dict[int, int] = {}
        circuit = self.circuit
        for component in reversed(circuit.order):
            out = circuit.gates[component].output
            mask = 1 << position[out] if out in position else 0
            for reader in circuit.readers.get(out, ()):
                mask |= reach[reader]
            reach[component] = mask
        if len(self._reach_cache) < 16:
            self._reach_cache[atoms] = reach
        return reach

    def prepare(self, inputs: Mapping[int, bool], checks: Checks) -> FaultContext | None:
        """Simulate the prediction; None when every observation matches it."""
        checks = sorted(checks)
        ins = {atom: int(value) for atom, value in inputs.items()}
        self.simulations += 1
        predicted = self.circuit.simulate(ins)
        wrong = 0
        for i, (atom, value) in enumerate(checks):
            if predicted[atom] != int(value):
                wrong |= 1 << i
        if not wrong:
            return None
        reach = self._reach(tuple(atom for atom, _ in checks))
        return FaultContext(checks, ins, reach, wrong)

    def with_base(self, ctx: FaultContext, extra: frozenset[int]) -> FaultContext:
        """The context in which ``extra`` (and ctx's base) are inverted in every lane.

        Its wrong nets are those that differ from the observation with the base
        inverted.  ``pairs`` on it finds the diagnoses base + {a, b}, valid when
        the minimum cardinality is |base| + 2 (every faulty gate then inverts).
        """
        base = ctx.base | extra
        self.simulations += 1
        values = self.circuit.simulate(ctx.inputs, flips={c: 1 for c in base})
        wrong = 0
        for i, (atom, value) in enumerate(ctx.checks):
            if values[atom] != int(value):
                wrong |= 1 << i
        return FaultContext(ctx.checks, ctx.inputs, ctx.reach, wrong, base)

    def _run(
        self,
        ctx: FaultContext,
        width: int,
        flips: dict[int, int],
        forced: dict[int, tuple[int, int]],
        flip_of: Callable[[int], int] | None = None,
    ) -> int:
        """Lanes (bit mask) in which every observation is reproduced."""
        full = (1 << width) - 1
        words = {atom: (full if v else 0) for atom, v in ctx.inputs.items()}
        self.simulations += 1
        self.lanes += width
        if ctx.base:
            flips = dict(flips)
            for c in ctx.base:
                flips[c] = flips.get(c, 0) ^ full
        values = self.circuit.simulate(words, width, flips=flips, forced=forced, flip_of=flip_of)
        ok = full
        for atom, value in ctx.checks:
            ok &= values[atom] if value else ~values[atom] & full
            if not ok:
                break
        return ok

    def singles(self, ctx: FaultContext) -> list[int]:
        """Every single-gate diagnosis (components), given that D = {} is not one."""
        wrong = ctx.wrong
        lanes = [c for c, mask in ctx.reach.items() if mask & wrong == wrong]
        if not lanes:
            return []
        ok = self._run(ctx, len(lanes), {c: 1 << i for i, c in enumerate(lanes)}, {})
        return sorted(c for i, c in enumerate(lanes) if ok >> i & 1)

    def pairs(
        self,
        ctx: FaultContext,
        lane_budget: int = PAIR_LANE_BUDGET,
        candidates: set[int] | None = None,
        expired: Callable[[], bool] | None = None,
    ) -> list[frozenset[int]] | None:
        """Every two-gate diagnosis, given that there is no single-gate one.

        Lanes form grids: a row inverts a gate a of the cone of w*, a column a
        partner b that passes the filter below, a lane both.  A lane that
        reproduces every observation is a diagnosis.  Small grids are packed
        side by side into simulations of up to ``lane_limit`` lanes.  None (undecided)
        when the grids would exceed ``lane_budget`` lanes, or when
        ``expired()`` turns true between two simulations.
        """
        wrong, reach = ctx.wrong, ctx.reach
        columns = sorted(
            c for c, mask in reach.items() if mask and (candidates is None or c in candidates) and c not in ctx.base
        )
        bits = [i for i in range(len(ctx.checks)) if wrong >> i & 1]
        if not bits:
            return []
        star = min(bits, key=lambda i: sum(1 for c in columns if reach[c] >> i & 1))
        firsts = [c for c in columns if reach[c] >> star & 1]
        if not firsts or not columns:
            return []
        # Filter: if b cannot reach an observed net o, b changes nothing in o's fan-in
        # cone (a path from b into it would reach o), so o takes the value it has with
        # a alone inverted.  Hence the nets a alone gets wrong must all be reachable
        # from b, and vice versa.  One single-inversion pass gives every gate's wrong nets.
        bad = self._wrong_alone(ctx, columns)
        groups: dict[tuple[int, int], list[int]] = {}
        for a in firsts:
            groups.setdefault((bad[a], reach[a]), []).append(a)
        grids = []
        total = 0
        for number, ((bad_a, reach_a), rows) in enumerate(groups.items()):
            if number & 63 == 63 and expired is not None and expired():
                return None
            cols = [c for c in columns if reach[c] & bad_a == bad_a and bad[c] & ~reach_a == 0]
            if cols:
                grids.append((rows, cols))
                total += len(rows) * len(cols)
                if total > lane_budget:
                    return None
        # Cut grids into blocks of at most lane_limit lanes and pack blocks side by side.
        blocks: list[tuple[list[int], list[int], int]] = []
        for rows_all, cols in grids:
            rows_per_chunk = max(1, self.lane_limit // len(cols))
            for start in range(0, len(rows_all), rows_per_chunk):
                blocks.append((rows_all[start : start + rows_per_chunk], cols, -1))
        found: set[frozenset[int]] = set()
        batch: list[tuple[list[int], list[int], int]] = []
        width = 0
        for rows, cols, _ in blocks:
            if batch and (width + len(rows) * len(cols) > self.lane_limit or len(batch) >= _BLOCKS_PER_PASS):
                if expired is not None and expired():
                    return None
                found.update(d for _, d in self._grids(ctx, batch))
                batch, width = [], 0
            batch.append((rows, cols, -1))
            width += len(rows) * len(cols)
        if batch:
            if expired is not None and expired():
                return None
            found.update(d for _, d in self._grids(ctx, batch))
        return list(found)

    def _wrong_alone(self, ctx: FaultContext, gates: list[int]) -> dict[int, int]:
        """Gate -> mask of the observed nets that are wrong with that gate alone inverted."""
        width = len(gates)
        full = (1 << width) - 1
        words = {atom: (full if v else 0) for atom, v in ctx.inputs.items()}
        self.simulations += 1
        self.lanes += width
        flips = {c: 1 << i for i, c in enumerate(gates)}
        for c in ctx.base:
            flips[c] = flips.get(c, 0) ^ full
        values = self.circuit.simulate(words, width, flips=flips)
        bad = dict.fromkeys(gates, 0)
        for position, (atom, value) in enumerate(ctx.checks):
            mismatch = values[atom] ^ (full if value else 0)
            if mismatch:
                for lane in _lanes_set(mismatch):
                    bad[gates[lane]] |= 1 << position
        return bad

    def _grids(
        self, ctx: FaultContext, blocks: list[tuple[list[int], list[int], int]]
    ) -> list[tuple[int, frozenset[int]]]:
        """One simulation of grid blocks side by side: (base, diagnosis) pairs.

        In a block (rows, cols, base) of rows x cols at lane offset o, lane
        o + i * len(cols) + j inverts rows[i] and cols[j], and every lane of the
        block inverts ``base`` too (none when it is negative); a lane that
        reproduces every observation gives {rows[i], cols[j]}, with ``base``
        when there is one.
        """
        layout = []  # (offset, rows, cols)
        width = 0
        for rows, cols, _ in blocks:
            layout.append((width, rows, cols))
            width += len(rows) * len(cols)
        parts: dict[int, list[tuple[int, int]]] = {}  # component -> (offset, column) or (offset, -1 - row)
        periods = []
        base_masks: dict[int, int] = {}
        for index, (offset, rows, cols) in enumerate(layout):
            size = len(rows) * len(cols)
            periods.append(_mask(list(range(0, size, len(cols))), size) << offset)
            for j, c in enumerate(cols):
                parts.setdefault(c, []).append((index, j))
            for i, a in enumerate(rows):
                parts.setdefault(a, []).append((index, -1 - i))
            base = blocks[index][2]
            if base >= 0:
                base_masks[base] = base_masks.get(base, 0) | ((1 << size) - 1) << offset

        def flip_of(component: int) -> int:
            entries = parts.get(component)
            mask = base_masks.get(component, 0)
            if entries is None:
                return mask
            for index, where in entries:
                offset, rows, cols = layout[index]
                if where >= 0:
                    mask |= periods[index] << where
                else:
                    mask |= ((1 << len(cols)) - 1) << (offset + (-1 - where) * len(cols))
            return mask

        ok = self._run(ctx, width, {}, {}, flip_of)
        out = []
        bounds = [offset for offset, _, _ in layout]
        for lane in _lanes_set(ok):
            index = bisect.bisect_right(bounds, lane) - 1
            offset, rows, cols = layout[index]
            i, j = divmod(lane - offset, len(cols))
            a, b = rows[i], cols[j]
            if a != b:
                base = blocks[index][2]
                out.append((base, frozenset((a, b)) if base < 0 else frozenset((base, a, b))))
        return out

    # -- three-gate diagnoses, many first members at once --------------------------------
    def triples(
        self, ctx: FaultContext, bases: Sequence[int], candidates: set[int], expired: Callable[[], bool] | None = None
    ) -> tuple[list[frozenset[int]], int]:
        """Every diagnosis {x, a, b} with x in ``bases``, given minimum cardinality 3.

        The bases are taken in order; the partners a, b of ``bases[i]`` are the
        members of ``candidates`` that are not ``bases[0..i]``.  This is
        ``pairs(with_base(ctx, {x}), ...)`` for each base in turn (at minimum
        cardinality 3 every faulty gate inverts its output, so {x, a, b} is a
        diagnosis iff {a, b} is a double fault of the circuit with x inverted),
        with the passes of many bases packed side by side (see
        :meth:`iter_triples`).  Returns the diagnoses, by base and then
        sorted, and how many leading bases were searched to the end (all of
        them unless ``expired()`` turned true between two passes).
        """
        found: list[frozenset[int]] = []
        done = 0
        for chunk, through in self.iter_triples(ctx, bases, candidates, expired):
            found.extend(chunk)
            done = through
        return found, done

    def iter_triples(
        self, ctx: FaultContext, bases: Sequence[int], candidates: set[int], expired: Callable[[], bool] | None = None
    ) -> Iterator[tuple[list[frozenset[int]], int]]:
        """:meth:`triples` chunk by chunk: (the chunk's diagnoses, bases searched so far).

        One pass gives, for each base x of a chunk (as many as fit in one pass
        of ``lane_limit`` lanes), the wrong nets with x alone inverted and with
        x and each partner inverted; the grids of every base of the chunk then
        share passes, each block inverting its own base.  On a circuit with
        little dominator structure (an array multiplier: hundreds of bases of
        a few thousand lanes each) the cost is then the lanes, not the passes.
        A chunk cut by ``expired()``, or whose last pass ends past it, yields
        nothing and ends the iteration (recording its diagnoses would be work past
        the deadline that grows with their number).
        """
        reach = ctx.reach
        assert not ctx.base, "the bases are inverted block by block"
        columns_all = sorted(c for c in candidates if reach.get(c))
        position = 0
        excluded: set[int] = set()
        while position < len(bases):
            if expired is not None and expired():
                return
            chunk: list[tuple[int, list[int]]] = []
            width = 0
            while position < len(bases):
                x = bases[position]
                cols = [c for c in columns_all if c not in excluded and c != x]
                if chunk and width + 1 + len(cols) > self.lane_limit:
                    break
                excluded.add(x)
                chunk.append((x, cols))
                width += 1 + len(cols)
                position += 1
            alone = self._wrong_alone_many(ctx, chunk, width)
            blocks: list[tuple[list[int], list[int], int]] = []
            for (x, cols), (wrong, bad) in zip(chunk, alone):
                blocks.extend((rows, block_cols, x) for rows, block_cols in self._pair_grids(wrong, bad, cols, reach))
            found = self._run_blocks(ctx, blocks, expired)
            if found is None or (found and expired is not None and expired()):
                return  # past the deadline: no work that grows with the chunk's diagnoses
            order = {x: i for i, (x, _) in enumerate(chunk)}
            keyed = {(order[base], *sorted(d - {base})): d for base, d in found}
            yield [keyed[key] for key in sorted(keyed)], position

    def _wrong_alone_many(
        self, ctx: FaultContext, chunk: list[tuple[int, list[int]]], width: int
    ) -> list[tuple[int, dict[int, int]]]:
        """For each (x, cols): the wrong nets with x alone inverted, and with x and each of cols."""
        positions: dict[int, list[int]] = {}
        ranges: dict[int, int] = {}
        offset = 0
        for x, cols in chunk:
            ranges[x] = ranges.get(x, 0) | ((1 << (1 + len(cols))) - 1) << offset
            for j, c in enumerate(cols):
                positions.setdefault(c, []).append(offset + 1 + j)
            offset += 1 + len(cols)
        flips = {c: _mask(lanes, width) for c, lanes in positions.items()}
        for x, mask in ranges.items():
            flips[x] = flips.get(x, 0) | mask
        full = (1 << width) - 1
        words = {atom: (full if v else 0) for atom, v in ctx.inputs.items()}
        self.simulations += 1
        self.lanes += width
        values = self.circuit.simulate(words, width, flips=flips)
        masks = _lane_masks([values[atom] ^ (full if value else 0) for atom, value in ctx.checks], width)
        out: list[tuple[int, dict[int, int]]] = []
        offset = 0
        for _x, cols in chunk:
            out.append((masks[offset], {c: masks[offset + 1 + j] for j, c in enumerate(cols)}))
            offset += 1 + len(cols)
        return out

    @staticmethod
    def _pair_grids(
        wrong: int, bad: dict[int, int], columns: list[int], reach: dict[int, int]
    ) -> list[tuple[list[int], list[int]]]:
        """The grids (rows, cols) that hold every two-gate diagnosis (the filter of :meth:`pairs`).

        ``wrong`` is the mask of wrong nets with nothing (more) inverted and
        ``bad[c]`` the wrong nets with c (also) inverted.  Columns with the
        same (reach, bad) pass or fail the filter together, so they are
        tested once per such class.  Rows are the columns that reach the wrong
        net whose cone holds the fewest of them (every two-gate diagnosis has a
        gate there).
        """
        bits = [i for i in range(wrong.bit_length()) if wrong >> i & 1]
        if not bits or not columns:
            return []
        classes: dict[tuple[int, int], list[int]] = {}
        for c in columns:
            classes.setdefault((bad[c], reach[c]), []).append(c)
        star = min(bits, key=lambda i: sum(len(m) for (_, r), m in classes.items() if r >> i & 1))
        # The filter is symmetric in a and b, so a class that is a row class too is a
        # column only of the row classes up to it: each pair of classes is tried once.
        rank = {key: i for i, key in enumerate(classes) if key[1] >> star & 1}
        grids = []
        for (bad_a, reach_a), rows in classes.items():
            mine = rank.get((bad_a, reach_a))
            if mine is None:
                continue
            cols = [
                c
                for key, members in classes.items()
                if key[1] & bad_a == bad_a and key[0] & ~reach_a == 0 and rank.get(key, mine) >= mine
                for c in members
            ]
            if cols:
                grids.append((rows, cols))
        return grids

    def _run_blocks(
        self, ctx: FaultContext, blocks: list[tuple[list[int], list[int], int]], expired: Callable[[], bool] | None
    ) -> list[tuple[int, frozenset[int]]] | None:
        """Simulate grid blocks (rows, cols, base), packed into passes: (base, diagnosis) pairs.

        None when ``expired()`` turns true before a pass.
        """
        pieces: list[tuple[list[int], list[int], int]] = []
        for rows_all, cols, base in blocks:
            rows_per_chunk = max(1, self.lane_limit // len(cols))
            for start in range(0, len(rows_all), rows_per_chunk):
                pieces.append((rows_all[start : start + rows_per_chunk], cols, base))
        found: list[tuple[int, frozenset[int]]] = []
        batch: list[tuple[list[int], list[int], int]] = []
        width = 0
        for rows, cols, base in pieces:
            if batch and (width + len(rows) * len(cols) > self.lane_limit or len(batch) >= _BLOCKS_PER_PASS):
                if expired is not None and expired():
                    return None
                found.extend(self._grids(ctx, batch))
                batch, width = [], 0
            batch.append((rows, cols, base))
            width += len(rows) * len(cols)
        if batch:
            if expired is not None and expired():
                return None
            found.extend(self._grids(ctx, batch))
        return found

    # -- swaps at minimum cardinality ---------------------------------------------------
    def swaps(
        self,
        ctx: FaultContext,
        tops: Sequence[frozenset[int]],
        candidates: Sequence[int],
        lane_batch: int = SWAP_LANE_BATCH,
        expired: Callable[[], bool] | None = None,
    ) -> list[frozenset[int]]:
        """Every diagnosis T - {r} + {c} for T in ``tops``, r in T, c in ``candidates``.

        Valid when every T is a minimum-cardinality diagnosis (cardinality k):
        a set of k gates whose flip simulation reproduces every observation is
        a diagnosis (that simulation is a model of it), of cardinality k, so
        minimum; and every minimum-cardinality diagnosis is found by its flip
        simulation (see the module docstring).  One lane per (T, r, c), tops
        packed side by side in simulations of at most ``lane_batch`` lanes;
        when ``expired()`` turns true between two of them, the swaps found so
        far are returned.
        """
        cands = list(candidates)
        m = len(cands)
        out: list[frozenset[int]] = []
        if not tops or not m:
            return out
        k = len(tops[0])
        block = k * m
        per_batch = max(1, lane_batch // block)
        column = _mask([i * m for i in range(k)], block)  # lanes (i, 0) for every row i
        for start in range(0, len(tops), per_batch):
            if expired is not None and expired():
                break
            chunk = [sorted(t) for t in tops[start : start + per_batch]]
            width = block * len(chunk)
            # Candidate j is flipped in the lanes (t, i, j) of every top t (one shift of the
            # column replicated over the tops: the bit patterns do not overlap), except in
            # the tops that hold it; a member r of top t is flipped in t's block but its row.
            columns = column * _mask([t * block for t in range(len(chunk))], width)
            flips = {c: columns << j for j, c in enumerate(cands)}
            position = {c: j for j, c in enumerate(cands)}
            for t, members in enumerate(chunk):
                base = t * block
                whole = ((1 << block) - 1) << base
                for i, r in enumerate(members):
                    j = position.get(r)
                    mask = flips.get(r, 0)
                    if j is not None:
                        mask ^= column << (base + j)
                    row = ((1 << m) - 1) << (base + i * m)
                    flips[r] = mask | (whole & ~row)
            ok = self._run(ctx, width, flips, {})
            rests = [[(*members[:i], *members[i + 1 :]) for i in range(k)] for members in chunk]
            for lane in _lanes_set(ok):
                t, where = divmod(lane, block)
                i, j = divmod(where, m)
                # A lane whose c is a member of t simulates k - 1 flips: never a diagnosis.
                out.append(frozenset((*rests[t][i], cands[j])))
        return out

    # -- dominator regions ---------------------------------------------------------------
    def regions(self, observed: tuple[int, ...]) -> dict[int, int]:
        """Component -> the root of its region: the outermost gate that dominates it.

        Gate d dominates gate g (g != d) when every path from g's output to an
        observed net passes through d, and g's own output is not observed (the
        post-dominators of flow graphs: Lengauer and Tarjan 1979; for circuits,
        the dominator-based diagnosis of Siddiqi and Huang, IJCAI 2007).  A gate
        dominated by no gate is a root, and every other gate belongs to the
        region of the root that dominates it (dominators of a gate form a chain,
        so that root is unique; regions are disjoint).  A fanout-free region is
        one special case: a gate read by exactly one gate is dominated by it.

        What makes a region a unit: a net inside the region is unobserved and is
        read only by gates of the region and its root (a reader outside it would
        lie on a path around the root).  So the region touches the rest of the
        circuit through its root's output alone, which is what
        :meth:`expand` and the search over roots rely on.

        Computed in reverse topological order, each gate's immediate dominator
        is the nearest common ancestor of its readers in the dominator tree
        (Cooper, Harvey and Kennedy 2001, "A simple, fast dominance algorithm";
        one pass suffices in an acyclic graph).
        """
        key = ("regions",) + observed
        cached = self._region_cache.get(key)
        if cached is not None:
            return cached
        seen = set(observed)
        circuit = self.circuit
        sink = -1
        idom: dict[int, int] = {}
        depth: dict[int, int] = {sink: 0}
        for component in reversed(circuit.order):
            out = circuit.gates[component].output
            readers = circuit.readers.get(out, ())
            if out in seen or not readers:
                d = sink
            else:
                d = readers[0]
                for other in readers[1:]:
                    a, b = d, other
                    while a != b:
                        if depth[a] >= depth[b]:
                            a = idom[a]
                        else:
                            b = idom[b]
                    d = a
                    if d == sink:
                        break
            idom[component] = d
            depth[component] = depth[d] + 1
        root: dict[int, int] = {}
        for component in reversed(circuit.order):
            d = idom[component]
            root[component] = component if d == sink else root[d]
        if len(self._region_cache) < 16:
            self._region_cache[key] = root
        return root

    def expand(
        self,
        ctx: FaultContext,
        tops: list[frozenset[int]],
        root: dict[int, int],
        expired: Callable[[], bool] | None = None,
        plain: list[Product] | None = None,
    ) -> tuple[list[Product], bool]:
        """Every minimum-cardinality diagnosis, from the ones made of region roots, as products.

        Given that the minimum cardinality is k = |T| for every T in ``tops``,
        and that ``tops`` holds every minimum-cardinality diagnosis made of
        roots only.  At minimum cardinality every gate of a diagnosis D must
        output the negation of its function (else D minus that gate is a
        smaller diagnosis), so D's model is its flip simulation.  D has at
        most one gate per region (two gates in one region can be replaced by
        the root alone: a smaller diagnosis), and a gate a inside region R(r)
        flips r's output in D's model (else D - a is a diagnosis), so
        D - a + r is a diagnosis of roots with the same values outside R(r).
        Conversely, for a root diagnosis T and r in T, T - r + a is a diagnosis
        iff flipping a, with the region's inputs as in T's flip simulation,
        flips r's output: everything outside R(r) is then exactly as in T's
        model.  The region's inputs come from outside it and upstream of it,
        and substitutions in other regions leave every value outside their
        own region unchanged, so the group is the union over T of the products
        of the per-root substitutes; the products are disjoint, since a
        diagnosis determines its roots.  One lane per top in one simulation,
        then each region alone, once per member, over all tops at once.

        Returns the products (one per top) and whether every substitute was
        examined.  When ``expired()`` turns true, the tops are returned alone
        (each is still a diagnosis), as ``plain`` when given (the same tops as
        products of singletons, built beforehand so that nothing past the
        deadline grows with their number), and the flag is False; past the
        deadline, products are built for at most 512 more tops, so an answer
        cut short may hold only some of the tops.
        """
        assert not ctx.base, "expansion starts from the prediction"
        members: dict[int, list[int]] = {}
        for component, r in root.items():
            if component != r and ctx.reach.get(component):
                members.setdefault(r, []).append(component)
        region_steps: dict[int, list[Step]] = {}
        for step in self.circuit.steps:
            r = root.get(step.component, step.component)
            if r in members:
                region_steps.setdefault(r, []).append(step)
        substitutes: dict[tuple[int, int], list[int]] = {}
        complete = not (expired is not None and expired())
        for start in range(0, len(tops), self.lane_limit):
            if not complete:
                break
            complete = self._substitutes(
                ctx, tops[start : start + self.lane_limit], start, members, region_steps, substitutes, expired
            )
        if not complete:  # out of time: each top alone, already canonical
            if plain is not None:
                return plain, False
            return self._alone(tops, expired), False
        products: list[Product] = []
        for t, top in enumerate(tops):
            if t & 511 == 511 and expired is not None and expired():
                return products, False  # the products built so far: diagnoses, not all of them
            products.append(Product.canonical([(r, *substitutes.get((t, r), ())) for r in top]))
        return products, complete

    def _substitutes(
        self,
        ctx: FaultContext,
        chunk: list[frozenset[int]],
        start: int,
        members: dict[int, list[int]],
        region_steps: dict[int, list[Step]],
        substitutes: dict[tuple[int, int], list[int]],
        expired: Callable[[], bool] | None,
    ) -> bool:
        """Add to ``substitutes[(top, root)]`` every member of the root's region that stands in
        for it, for the tops of ``chunk`` (numbered from ``start``): one flip simulation with a
        lane per top, then each region's members evaluated over all lanes at once.  Whether
        every member was examined (False: ``expired()`` turned true)."""
        width = len(chunk)
        full = (1 << width) - 1
        in_top: dict[int, list[int]] = {}
        for lane, top in enumerate(chunk):
            for r in top:
                in_top.setdefault(r, []).append(lane)
        flips = {c: _mask(lanes, width) for c, lanes in in_top.items()}
        words = {atom: (full if v else 0) for atom, v in ctx.inputs.items()}
        self.simulations += 1
        self.lanes += width
        values = self.circuit.simulate(words, width, flips=flips)
        for r, lanes_r in flips.items():
            if r not in members:
                continue
            if expired is not None and expired():
                return False
            steps = region_steps[r]
            out = steps[-1].output
            normal = values[out] ^ lanes_r  # r's own function in the lanes where r is flipped
            # A member's flip changes nothing before its own step (topological order),
            # and ``values`` holds the region's normal nets, so evaluation starts there.
            at = {step.component: i for i, step in enumerate(steps)}
            for count, a in enumerate(members[r]):
                if count & 7 == 7 and expired is not None and expired():
                    return False
                changed = (Circuit.evaluate(steps[at[a] :], values, full, a) ^ normal) & lanes_r
                for lane in _lanes_set(changed):
                    substitutes.setdefault((start + lane, r), []).append(a)
        return True

    @staticmethod
    def _alone(tops: list[frozenset[int]], expired: Callable[[], bool] | None) -> list[Product]:
        """Each top as a product of singletons, as many as there is time for past ``expired``."""
        out: list[Product] = []
        for t, top in enumerate(tops):
            if t & 511 == 511 and expired is not None and expired():
                break
            out.append(Product(tuple((r,) for r in sorted(top))))
        return out
