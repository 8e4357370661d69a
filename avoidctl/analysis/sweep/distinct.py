"""The distinct rows of an array of settings, found in bounded memory: a grid's curves and
sensing groups, and the walk's series of combinations that share their s."""

from __future__ import annotations

import numpy as np

STEP = 1 << 14  # rows worked on at a time (numpy's temporaries bounded)


def distinct_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(each row's index among the distinct rows, the index of each distinct row's first
    appearance), numbered in the order they first appear. Rows are alike when their bits
    are (the settings are finite numbers, or infinite: never NaN): sorted by them once,
    then walked STEP rows at a time, so that besides the answer this takes some 32 bytes
    a row (np.unique took 100, and a dict of tuples 200; np.unique of rows, axis=0, also
    took 8 ms for a fit's 4,096 points)."""
    count = len(rows)
    bits = rows.view(np.uint64)
    order = np.lexsort(bits.T[::-1])  # stable: the first of equal rows is the first seen
    curve = np.empty(count, dtype=np.intp)
    firsts, made, last = [], 0, None
    for at in (order[i : i + STEP] for i in range(0, count, STEP)):
        sorted_rows = bits[at]
        new = np.empty(len(at), dtype=bool)
        new[0] = last is None or bool((sorted_rows[0] != last).any())
        new[1:] = (sorted_rows[1:] != sorted_rows[:-1]).any(axis=1)
        ids = np.cumsum(new) + (made - 1)
        curve[at] = ids
        firsts.append(at[new])
        made, last = int(ids[-1]) + 1, sorted_rows[-1]
    del order
    first = np.concatenate(firsts) if firsts else np.empty(0, dtype=np.intp)
    del firsts
    rank = np.empty(len(first), dtype=np.intp)  # sorted order -> order of first appearance
    rank[np.argsort(first)] = np.arange(len(first))
    for i in range(0, count, STEP):
        curve[i : i + STEP] = rank[curve[i : i + STEP]]
    first.sort()
    return curve, first
