"""Vectorised CSV text for large numeric tables: numpy only, no Python loop over the values.

:func:`format_rows` joins equal-length columns into CSV rows: fields separated by ``,``, every
row ended by ``\\n`` (the last one too), ``b""`` for zero rows. A column is made by one of the
constructors below, and each field is written exactly by the rule of its kind:

* :func:`integer`: decimal digits, ``-`` for negatives, no leading zeros; the whole int64 range
  (``INT64_MIN`` included) and, for uint64 arrays, the whole uint64 range.
* :func:`real`: byte-identical to Python's ``'%.{digits}g' % x`` for every float64
  (1 <= digits <= 15, default 12): the exact binary value correctly rounded (half to even) to
  ``digits`` significant digits, trailing zeros and a bare ``.`` dropped; positional when the
  decimal exponent E of the rounded value has ``-4 <= E < digits`` (``0.0001``, ``123456789012``),
  else ``d.ddde-05`` / ``d.ddde+12`` (two exponent digits at least, three when needed).
  ``0.0`` is ``0`` and ``-0.0`` is ``-0`` (as ``%g``), ``inf``/``-inf`` are ``inf``/``-inf``,
  NaN is an empty field.
* :func:`boolean`: int8 codes -1 (missing) / 0 / 1 as ``""`` / ``false`` / ``true``.
* :func:`category`: ``labels[index]``, index -1 an empty field; labels are printable ASCII
  without ``,`` or ``"`` (no CSV quoting is ever needed).
* :func:`nanoseconds`: integer ns as seconds with nine decimals, exactly (``-`` for negatives).

:func:`cell_text` gives the text of one value exactly as a table writes it.

How (all of it array arithmetic on whole columns): every field becomes a few little-endian
uint64 words holding its leading separator (``\\n`` for the first column: it ends the previous
row) and its characters, NUL-padded; digits come from a 10000-entry table of 4-character
groups, the decimal point is put in by masks and shifts, lengths by table masks. The words of
all columns fill one ``(rows, words)`` matrix whose non-NUL bytes, taken row-major
(``bytes.translate`` deletes the NULs), are the table (less its first ``\\n``, plus a final one).

Repeated values are rendered once. Within a chunk of rows, a column's values are compared bit
for bit with their predecessors (so a run of NaN is one run and ``-0.0`` is not ``0.0``): a
column whose runs are long enough (``_RUN_ROWS_THAT_PAY``) is rendered once per run and its
words repeated down the run; the columns constant over the chunk are rendered once, one call
per kind of field, and the text of adjacent ones joined into one literal, stored once in the
matrix for all its rows.

Exact mantissas: ``|x| * 10**s`` (or ``|x| / 10**-s``) with an exactly representable power of
ten, rounded by ``rint``, is correctly rounded unless the product is exactly a half, and then
the error-free (Dekker) product's low part decides. That covers exponents s in -22..22
(1e-11 <= |x| < 1e34 for 12 digits); beyond, the power is a double-double and a value that
still lies within ~2**-40 of a half (none in 10**7 random floats) is rounded with Python's
exact fractions (the only Python loop, over those values alone). E comes from ``log10`` and is
corrected both ways: a mantissa of 10**digits moves it up, one below 10**(digits-1) down, and
one of exactly 10**(digits-1) is retried one lower (the smallest E that fits is %e's).

Why: the replay writes one row per input sample, and Python's ``%`` formatting costs ~10 µs a
row; this costs a few µs (figures: README, Performance; ``bench/bench_table_format.py``). Rows
are rendered a whole call of the replay at a time, as a rendering costs per call as well as per
row.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction
from functools import cache

import numpy as np

__all__ = [
    "Column",
    "boolean",
    "category",
    "cell_text",
    "format_rows",
    "integer",
    "nanoseconds",
    "real",
]

_U64 = np.uint64
_CHUNK = 32768  # rows rendered at a time (runs are looked for within them)
_BLOCK = 1024  # rows joined at a time
_ZERO, _DOT, _MINUS, _COMMA, _NEWLINE = 0x30, 0x2E, 0x2D, 0x2C, 0x0A

# ---------------------------------------------------------------------------- lookup tables
_V4 = np.arange(10000, dtype=np.int64)
_DIGITS4 = np.stack([_V4 // 1000, _V4 // 100 % 10, _V4 // 10 % 10, _V4 % 10], axis=1)  # (10000, 4)
_T4 = (
    ((_DIGITS4 + _ZERO).astype(np.uint64) << (np.arange(4, dtype=np.uint64) * _U64(8)))
    .sum(axis=1)
    .astype(np.uint64)
)
_T4HI = _T4 << _U64(32)  # the same 4 characters in bytes 4..7
_NONZERO4 = _DIGITS4 != 0
# 1 + last non-zero digit
_LAST_NZ4 = np.where(_NONZERO4.any(axis=1), 4 - np.argmax(_NONZERO4[:, ::-1], axis=1), 0)
# first non-zero digit
_FIRST_NZ4 = np.where(_NONZERO4.any(axis=1), np.argmax(_NONZERO4, axis=1), 4)
# for group q of a rendering: characters up to its last non-zero digit (0: none) / its first
# non-zero digit (99: none)
_LAST_NZ_Q = [np.where(_LAST_NZ4 > 0, _LAST_NZ4 + 4 * q, 0).astype(np.intp) for q in range(5)]
_FIRST_NZ_Q = [np.where(_FIRST_NZ4 < 4, _FIRST_NZ4 + 4 * q, 99).astype(np.intp) for q in range(5)]
_P10F = np.array([10.0**k for k in range(23)])  # the exactly representable powers of ten
_SPLIT = 134217729.0  # 2**27 + 1 (Dekker's split)
_FAR_UNSURE = (
    2.0**-40
)  # double-double rounding decisions closer to a half than this are redone exactly


def _words_of(table: np.ndarray) -> list[np.ndarray]:
    """uint8 (rows, 8*nwords) -> one uint64 table per word (byte 0 lowest)."""
    words = np.ascontiguousarray(table).view("<u8")
    return [np.ascontiguousarray(words[:, j]).astype(np.uint64) for j in range(words.shape[1])]


def _byte_table(rows: int, nwords: int, fill) -> list[np.ndarray]:
    """Per-word tables of ``fill(k, byte_index) -> uint8 array`` for k in 0..rows-1."""
    k = np.arange(rows)[:, None]
    b = np.arange(8 * nwords)[None, :]
    return _words_of(np.broadcast_to(fill(k, b), (rows, 8 * nwords)).astype(np.uint8))


@cache
def _prefix_masks(nwords: int) -> list[np.ndarray]:
    """Word j of the mask of the bytes below k, for k in 0..8*nwords."""
    return _byte_table(8 * nwords + 1, nwords, lambda k, b: np.where(b < k, 0xFF, 0))


def _groups(n: np.ndarray, ngroups: int) -> list[np.ndarray]:
    """4-digit groups (intp, most significant first) of integers 0 <= n < 10**(4*ngroups)."""
    if ngroups == 5:  # n may exceed int64: split off the top group in uint64
        n = n.astype(np.uint64, copy=False)
        top = n // _U64(10**16)
        return [top.astype(np.intp)] + _groups((n - top * _U64(10**16)).astype(np.int64), 4)
    n = n.astype(np.int64)  # a copy: worked on in place
    if ngroups == 4:
        hi = n // 100000000
        n -= hi * 100000000
        g0 = hi // 10000
        hi -= g0 * 10000
        g2 = n // 10000
        n -= g2 * 10000
        return [g0, hi, g2, n]
    out = []
    for _ in range(ngroups - 1):
        hi = n // 10000
        n -= hi * 10000
        out.append(n)
        n = hi
    out.append(n)
    return out[::-1]


def _group_words(groups: list[np.ndarray]) -> list[np.ndarray]:
    """Characters of the groups, group q at bytes 4q..4q+3."""
    words = []
    for j in range(0, len(groups), 2):
        w = np.take(_T4, groups[j])
        if j + 1 < len(groups):
            w |= np.take(_T4HI, groups[j + 1])
        words.append(w)
    return words


def _shift_bytes(words: list[np.ndarray], nbytes: int, nout: int) -> list[np.ndarray]:
    """Multi-word little-endian shift by a constant number of bytes (> 0: towards higher bytes)."""
    out = []
    for j in range(nout):
        acc = None
        for i, w in enumerate(words):
            shift = 8 * (8 * (i - j) + nbytes)  # bits by which word i moves up into word j
            if -64 < shift < 64:
                part = w << _U64(shift) if shift >= 0 else w >> _U64(-shift)
                acc = part if acc is None else acc.__ior__(part)
        out.append(acc if acc is not None else np.zeros_like(words[0]))
    return out


def _or_at(words: list[np.ndarray], rows: np.ndarray, value: np.ndarray, pos: np.ndarray) -> None:
    """words[j][rows] |= value put at byte ``pos`` >= 0 (a value of at most 8 bytes, top bit
    clear)."""
    q = pos >> 3
    r = (pos & 7).astype(np.uint64) << _U64(3)
    low = value << r  # the part in word q
    high = (value >> _U64(1)) >> (_U64(63) - r)  # the part in word q + 1 (none when r == 0)
    zero = _U64(0)
    for j, w in enumerate(words):
        w[rows] |= np.where(q == j, low, zero) | np.where(q == j - 1, high, zero)


# ------------------------------------------------------------------ exact decimal mantissas
def _two_product(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """p, e with p = fl(a*b) and a*b = p + e exactly (Dekker; no FMA needed)."""
    p = a * b
    c = _SPLIT * a
    ah = c - (c - a)
    al = a - ah
    c = _SPLIT * b
    bh = c - (c - b)
    bl = b - bh
    e = ((ah * bh - p) + ah * bl + al * bh) + al * bl
    return p, e


@cache
def _pow10_dd() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For s in -400..400: 10**s = (hi + lo) * 2**g, hi in [1, 2) and lo its rounding error."""
    his, los, gs = [], [], []
    for s in range(-400, 401):
        exact = Fraction(10) ** s
        g = exact.numerator.bit_length() - exact.denominator.bit_length()
        scaled = exact / Fraction(2) ** g
        while scaled >= 2:
            g, scaled = g + 1, scaled / 2
        while scaled < 1:
            g, scaled = g - 1, scaled * 2
        hi = float(scaled)
        his.append(hi)
        los.append(float(scaled - Fraction(hi)))
        gs.append(g)
    return np.array(his), np.array(los), np.array(gs, dtype=np.int64)


def _settle_ties(m: np.ndarray, t: np.ndarray, low: np.ndarray, rows: np.ndarray) -> None:
    """m[rows] was rint(p) with p - m = t = +-0.5 exactly; the true value is p + low."""
    m[rows] += (t == 0.5) & (low > 0)
    m[rows] -= (t == -0.5) & (low < 0)


def _round_scaled(a: np.ndarray, s: np.ndarray) -> np.ndarray:
    """round_half_even(a * 10**s) as float64 (exactly), a > 0 finite, results below 2**52."""
    smin, smax = int(s.min()), int(s.max())
    near = smin >= 0 and smax <= 22
    sc = s if near else np.clip(s, 0, 22)
    p = a * np.take(_P10F, sc)
    m = np.rint(p)
    t = p - m  # exact
    if (
        t.max() == 0.5 or t.min() == -0.5
    ):  # p is exactly a half: the product's rounding error decides
        ties = np.flatnonzero(np.abs(t) == 0.5)
        if not near:
            ties = ties[(s[ties] >= 0) & (s[ties] <= 22)]
        _settle_ties(m, t[ties], _two_product(a[ties], np.take(_P10F, sc[ties]))[1], ties)
    if near:
        return m
    div = np.flatnonzero((s < 0) & (s >= -22))
    if div.size:  # a / 10**u, one rounding; an exact half is settled by the sign of a - p * 10**u
        ad, d = a[div], np.take(_P10F, -s[div])
        p = ad / d
        md = np.rint(p)
        t = p - md
        half = np.flatnonzero(np.abs(t) == 0.5)
        if half.size:
            hi, lo = _two_product(p[half], d[half])
            rest = ad[half] - hi  # exact (Sterbenz); a - p * 10**u = rest - lo
            low = np.where(rest > lo, 1.0, np.where(rest < lo, -1.0, 0.0))
            _settle_ties(md, t[half], low, half)
        m[div] = md
    far = np.flatnonzero((s < -22) | (s > 22))
    if far.size:
        m[far] = _round_far(a[far], s[far])
    return m


def _round_far(a: np.ndarray, s: np.ndarray) -> np.ndarray:
    """round_half_even(a * 10**s) for |s| > 22, where no exact tie exists (10**s needs more
    than 53 bits): a double-double power of ten, and exact fractions for the few values that
    lie too close to a half for it to tell."""
    his, los, gs = _pow10_dd()
    k = s + 400
    big = np.ldexp(a, np.take(gs, k))  # exact: only the exponent changes
    p, e = _two_product(big, np.take(his, k))
    e += big * np.take(los, k)  # a * 10**s = p + e within ~2**-104 relative
    m = np.rint(p)
    t = p - m
    up = (t - 0.5) + e  # t - 0.5 and t + 0.5 are exact
    down = (t + 0.5) + e
    m += up > 0
    m -= down < 0
    for i in np.flatnonzero((np.abs(up) < _FAR_UNSURE) | (np.abs(down) < _FAR_UNSURE)):
        m[i] = round(Fraction(float(a[i])) * Fraction(10) ** int(s[i]))  # practically never
    return m


def _decimal_mantissa(a: np.ndarray, digits: int) -> tuple[np.ndarray, np.ndarray]:
    """(M, E) for finite a > 0: M = round_half_even(a / 10**(E - digits + 1)) with
    10**(digits-1) <= M < 10**digits (float64, exact) and E the rounded value's exponent."""
    e = np.floor(np.log10(a)).astype(np.int64)
    m = _round_scaled(a, (digits - 1) - e)
    lo, hi = 10.0 ** (digits - 1), 10.0**digits
    for _ in range(4):
        low = m.min()
        if low >= lo and m.max() < hi:
            break
        bad = np.flatnonzero((m >= hi) | (m < lo))  # log10 off by one, or rounded up to 10**digits
        e[bad] += np.where(m[bad] >= hi, 1, -1)
        m[bad] = _round_scaled(a[bad], (digits - 1) - e[bad])
    else:  # pragma: no cover
        raise AssertionError("decimal exponent did not settle")
    if (
        m.min() == lo
    ):  # 10**(digits-1) may come from an E one too high (log10 rounded up to E + 1):
        edge = np.flatnonzero(m == lo)  # the value's own exponent is the smallest that fits
        finer = _round_scaled(a[edge], digits - e[edge])
        fits = np.flatnonzero(finer < hi)
        m[edge[fits]] = finer[fits]
        e[edge[fits]] -= 1
    return m, e


# -------------------------------------------------------------------------------- columns
class Column:
    """One column of a table: kind, values and options; made by the constructors below."""

    __slots__ = ("kind", "name", "values", "options")

    def __init__(self, kind: str, values: np.ndarray, name: str = "", **options):
        if values.ndim != 1:
            raise ValueError(
                f"{kind} column {name!r}: values must be one-dimensional, got shape {values.shape}"
            )
        self.kind, self.name, self.values, self.options = kind, name, values, options

    def __len__(self) -> int:
        return self.values.shape[0]

    def __repr__(self) -> str:
        return f"<{self.kind} column {self.name!r}: {len(self)} values>"


def _integer_array(values, what: str) -> np.ndarray:
    v = np.asarray(values)
    if v.size == 0 and v.dtype.kind not in "iu":
        v = v.astype(np.int64)
    if v.dtype.kind not in "iu":
        raise TypeError(f"{what}: needs integers, got {v.dtype}")
    return v


def integer(values, name: str = "") -> Column:
    """Decimal integers (any integer dtype; int64 and uint64 in full)."""
    v = _integer_array(values, f"integer column {name!r}")
    return Column(
        "integer", v.astype(np.uint64 if v.dtype.kind == "u" else np.int64, copy=False), name
    )


def real(values, digits: int = 12, name: str = "") -> Column:
    """Floats as ``'%.{digits}g' % x`` (NaN: empty); 1 <= digits <= 15."""
    if (
        isinstance(digits, bool)
        or not isinstance(digits, (int, np.integer))
        or not 1 <= digits <= 15
    ):
        raise ValueError(
            f"real column {name!r}: digits must be an integer in 1..15, got {digits!r}"
        )
    return Column("real", np.asarray(values, dtype=np.float64), name, digits=int(digits))


_NS_PER_S = 1_000_000_000


def nanoseconds(values, name: str = "") -> Column:
    """Integer nanoseconds written as seconds with nine decimals, exactly (``-`` for negatives):
    1780300800002000000 → ``1780300800.002000000``; the whole int64 range."""
    v = _integer_array(values, f"nanoseconds column {name!r}")
    if v.dtype == np.uint64 and v.size and v.max() > np.iinfo(np.int64).max:
        raise ValueError(f"nanoseconds column {name!r}: a value above the int64 range")
    return Column("nanoseconds", v.astype(np.int64, copy=False), name)


_BOOLEAN_LABELS = ("false", "true")


def boolean(values, name: str = "") -> Column:
    """int8 codes: -1 missing (empty field), 0 ``false``, 1 ``true`` (a bool array also works)."""
    v = np.asarray(values)
    v = _integer_array(v.astype(np.int8) if v.dtype == np.bool_ else v, f"boolean column {name!r}")
    if v.size and (v.min() < -1 or v.max() > 1):
        raise ValueError(f"boolean column {name!r}: codes must be -1, 0 or 1")
    return Column("category", v.astype(np.intp), name, labels=_BOOLEAN_LABELS)


def category(index, labels: Sequence[str], name: str = "") -> Column:
    """``labels[index]``, index -1 an empty field; labels: printable ASCII without , or "."""
    labels = tuple(labels)
    for label in labels:
        if (
            not isinstance(label, str)
            or not label.isascii()
            or not label.isprintable()
            or "," in label
            or '"' in label
        ):
            raise ValueError(
                f'category column {name!r}: label {label!r} is not printable ASCII without , or "'
            )
    v = _integer_array(index, f"category column {name!r}")
    if v.size and (v.min() < -1 or v.max() >= len(labels)):
        raise ValueError(f"category column {name!r}: an index outside -1..{len(labels) - 1}")
    return Column("category", v.astype(np.intp), name, labels=labels)


# ---------------------------------------------------------------------------- real fields
# A real field, byte by byte: [slot][digits before the point]['.'][digits after it][e+XX]
# then NULs. The slot is two bytes: NUL and the separator (positive), or the separator and '-'.
_NO_ROWS = np.empty(0, dtype=np.intp)


class _RealLayout:
    """Tables of the real fields of one number of digits and one separator.

    A value of mantissa M and exponent E (:func:`_decimal_mantissa`) has the exponent class
    c = clip(E, -5, digits) + 5. Its digit string is the ``width``-character rendering of
    M * scale[c]: M's digits, led by the zeros of ``0.000ddd`` when -4 <= E < 0, zeros after.
    The first ``point_code[c] // 2`` of its characters stand before the point; the tables
    below are indexed by code = point_code[c] + negative."""

    def __init__(self, digits: int, sep: int):
        self.width = width = max(16, digits + 4)
        self.ngroups = -(-width // 4)
        self.lead = 4 * self.ngroups - width  # characters of the rendering that are always zeros
        e = np.arange(-5, digits + 1)
        self.scientific = (e < -4) | (e >= digits)
        shift = np.where(~self.scientific & (e < 0), width - digits + e, width - digits)
        self.scale = (10 ** shift.astype(object)).astype(
            np.uint64 if self.ngroups == 5 else np.int64
        )
        before_point = np.where(self.scientific | (e < 0), 1, e + 1)
        self.point_code = (2 * before_point).astype(np.intp)
        self.nwords = 3  # the longest field: slot, 16 characters, point, e-308
        string_words = -(-width // 8)
        codes = 2 * width + 2
        # by code: the mask of the digit string's bytes before the point
        self.before_point = _byte_table(
            codes, string_words, lambda k, b: np.where(b < k // 2, 0xFF, 0)
        )

        def slot_and_point(k, b):
            negative = k % 2 == 1
            return (
                np.where(b == k // 2 + 2, _DOT, 0)
                + np.where((b == 0) & negative, sep, 0)
                + np.where(b == 1, np.where(negative, _MINUS, sep), 0)
            )

        # by code: the slot and the point at byte 2 + digits before it
        self.slot_and_point = _byte_table(codes, self.nwords, slot_and_point)
        self.keep = _prefix_masks(self.nwords)  # by length: the mask of its bytes
        self.slot = [_U64(sep << 8), _U64(sep | _MINUS << 8)]  # positive, negative
        self.inf = _U64(int.from_bytes(b"inf", "little") << 16)
        texts = [b"e%+03d" % ex for ex in range(-400, 401)]  # by E + 400
        self.suffix = np.array([int.from_bytes(t, "little") for t in texts], dtype=np.uint64)
        self.suffix_len = np.array([len(t) for t in texts], dtype=np.intp)


@cache
def _real_layout(digits: int, sep: int) -> _RealLayout:
    return _RealLayout(digits, sep)


def _render_real(col: Column, x: np.ndarray, sep: int) -> list:
    """The words of the fields ``'%.{digits}g' % x`` (NaN: empty), see :class:`_RealLayout`.

    The idea: M, the value correctly rounded to ``digits`` significant digits, is an exact
    integer, and the %g text is its digits with the point put in and trailing zeros cut. So M
    (scaled to bring in the zeros of ``0.000ddd``) is written as one fixed-width digit string
    in uint64 words; a mask splits the words at the point, and the part before it moves up two
    bytes (room for the slot), the part after three (the slot and the point); a length mask
    drops the trailing zeros, and the point when no digit follows. ``e+XX``, NaN and inf are
    put in last. Returns (word, mask) pairs when nothing is put in last (the mask is applied
    while the words are stored), else the words."""
    digits = col.options["digits"]
    lay = _real_layout(digits, sep)
    negative = np.signbit(x)
    mantissa, exponent, special = _real_decimals(x, digits)
    exponent_class = exponent + 5
    if exponent.min() < -5 or exponent.max() > digits:
        np.clip(exponent_class, 0, digits + 5, out=exponent_class)
    digit_words, significant = _digit_string(lay, mantissa, exponent_class)
    code = np.take(lay.point_code, exponent_class)
    code += negative
    before_point = code >> 1
    length = np.maximum(significant, before_point)  # the digits shown
    length += significant > before_point  # the point, when a digit follows it
    length += 2  # the slot
    scientific = _NO_ROWS
    if exponent.min() < -4 or exponent.max() >= digits:
        scientific = np.flatnonzero(np.take(lay.scientific, exponent_class))
    longest = int(length.max())  # >= 3, and NaN or inf (5 bytes at most) fit in the first word
    if scientific.size:
        suffix_len = np.take(lay.suffix_len, exponent[scientific] + 400)
        longest = max(longest, int((length[scientific] + suffix_len).max()))
    nwords = (longest + 7) // 8
    words = _put_point(lay, digit_words, code, int(before_point.max()), nwords)
    keep = [np.take(lay.keep[j], length) for j in range(nwords)]
    if not scientific.size and not special.size:
        return list(zip(words, keep))
    for word, mask in zip(words, keep):
        word &= mask
    if scientific.size:
        suffix = np.take(lay.suffix, exponent[scientific] + 400)
        _or_at(words, scientific, suffix, length[scientific])
    if special.size:
        _write_special(lay, words, x, negative, special)
    return words


def _real_decimals(x: np.ndarray, digits: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M, E, special): the decimal mantissa and exponent of |x| (:func:`_decimal_mantissa`),
    M = 0 and E = 0 for zeros, NaN and infinities; special: the rows of NaN and infinities."""
    a = np.abs(x)
    if a.min() > 0 and a.max() < np.inf:  # NaN fails both
        mantissa, exponent = _decimal_mantissa(a, digits)
        return mantissa, exponent, _NO_ROWS
    regular = (a > 0) & (a < np.inf)
    mantissa, exponent = _decimal_mantissa(np.where(regular, a, 1.0), digits)
    irregular = np.flatnonzero(~regular)
    mantissa[irregular] = 0.0  # zero: the digit "0", E = 0
    exponent[irregular] = 0
    return mantissa, exponent, irregular[x[irregular] != 0]


def _digit_string(
    lay: _RealLayout, mantissa: np.ndarray, exponent_class: np.ndarray
) -> tuple[list[np.ndarray], np.ndarray]:
    """The words of the digit string (``lay.width`` characters from byte 0) and the number of
    its characters up to the last non-zero one (0 for M = 0)."""
    n = mantissa.astype(lay.scale.dtype)
    n *= np.take(lay.scale, exponent_class)
    groups = _groups(n, lay.ngroups)
    words = _group_words(groups)
    significant = np.take(_LAST_NZ_Q[0], groups[0])
    for q in range(1, lay.ngroups):
        np.maximum(significant, np.take(_LAST_NZ_Q[q], groups[q]), out=significant)
    if lay.lead:  # the first characters of the rendering are zeros that are never shown
        words = _shift_bytes(words, -lay.lead, len(words))
        significant -= lay.lead
        np.maximum(significant, 0, out=significant)
    return words, significant


def _put_point(
    lay: _RealLayout,
    digit_words: list[np.ndarray],
    code: np.ndarray,
    most_before: int,
    nwords: int,
) -> list[np.ndarray]:
    """``nwords`` words of [slot][digits before the point]['.'][digits after it] (and the digit
    string's trailing zeros, for the length mask to cut): each digit word is split at the point
    by a mask (``most_before``: the most digits before a point) and its parts shifted up over
    the words of the slot and the point. Works on the digit words in place."""
    words = [
        np.take(lay.slot_and_point[j], code) if j == 0 or most_before + 2 >= 8 * j else None
        for j in range(nwords)
    ]
    shifted = np.empty_like(digit_words[0])
    for j, word in enumerate(digit_words[:nwords]):
        if most_before > 8 * j:  # some points fall in this word: split it
            before = np.take(lay.before_point[j], code)
            before &= word
            after = np.bitwise_xor(word, before, out=word)
        else:
            before, after = None, word
        # by 2 bytes before the point, 3 after it: within word j, and the overflow into j + 1
        _or_shifted(words, j, before, 16, shifted)
        _or_shifted(words, j, after, 24, shifted)
        if j + 1 < nwords:
            _or_shifted(words, j + 1, before, -48, shifted)
            _or_shifted(words, j + 1, after, -40, shifted)
    return [np.zeros_like(digit_words[0]) if w is None else w for w in words]


def _or_shifted(
    words: list, dst: int, part: np.ndarray | None, bits: int, scratch: np.ndarray
) -> None:
    """words[dst] |= part shifted up by ``bits`` (down when negative); a None word takes a copy,
    a None part is nothing. ``scratch``: an array like part to shift into."""
    if part is None:
        return
    if bits > 0:
        np.left_shift(part, _U64(bits), out=scratch)
    else:
        np.right_shift(part, _U64(-bits), out=scratch)
    if words[dst] is None:
        words[dst] = scratch.copy()
    else:
        words[dst] |= scratch


def _write_special(
    lay: _RealLayout,
    words: list[np.ndarray],
    x: np.ndarray,
    negative: np.ndarray,
    special: np.ndarray,
) -> None:
    """Overwrite the rows ``special`` with the slot alone (NaN) or the slot and ``inf``."""
    for word in words:
        word[special] = 0
    nan = np.isnan(x[special])
    infinity = np.where(negative[special], lay.slot[1] | lay.inf, lay.slot[0] | lay.inf)
    words[0][special] = np.where(nan, lay.slot[0], infinity)


# ----------------------------------------------------------------------- right-aligned fields
def _right_aligned(
    groups: list[np.ndarray],
    neg: np.ndarray,
    tail: list[np.ndarray] | None,
    tail_len: int,
    sep: int,
) -> list[np.ndarray]:
    """[NUL padding][separator][-][digits without leading zeros][tail], ending at the last byte.

    groups: 4-digit groups of the integer part; tail: ``tail_len`` characters at bytes 0..."""
    ndigits = 4 * len(groups)
    first = np.take(_FIRST_NZ_Q[0], groups[0])
    for q in range(1, len(groups)):
        np.minimum(first, np.take(_FIRST_NZ_Q[q], groups[q]), out=first)
    nd = ndigits - first
    np.maximum(nd, 1, out=nd)  # zero: one digit
    widest = int(nd.max(initial=1))
    nw = (widest + tail_len + 2 + 7) // 8
    end = 8 * nw - tail_len  # the digits end here
    words = _shift_bytes(_group_words(groups), end - ndigits, nw)
    tables = _right_tables(nw, end, sep)
    code = nd * 2
    code += neg
    for w, keep, lead in zip(words, tables[0], tables[1]):
        w &= np.take(keep, code)
        w |= np.take(lead, code)
    if tail is not None:
        for w, t in zip(words, _shift_bytes(tail, end, nw)):
            w |= t
    return words


@cache
def _right_tables(nw: int, end: int, sep: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """By code = 2 * shown digits + negative: the mask of the shown digits before byte ``end``
    and the separator and sign before them."""
    rows = 2 * (end + 1)

    def keep(code, b):
        return np.where((b >= end - code // 2) & (b < end), 0xFF, 0)

    def lead(code, b):
        start = end - code // 2  # first shown digit
        neg = code % 2
        return np.where(b == start - 1 - neg, sep, 0) + np.where(
            (neg == 1) & (b == start - 1), _MINUS, 0
        )

    return _byte_table(rows, nw, keep), _byte_table(rows, nw, lead)


def _ngroups_for(maximum: int) -> int:
    return max(1, -(-len(str(int(maximum))) // 4))


def _render_integer(col: Column, v: np.ndarray, sep: int) -> list[np.ndarray]:
    if v.dtype == np.uint64:
        neg = np.zeros(v.shape, dtype=bool)
        mag = v
    else:
        neg = v < 0
        u = v.view(np.uint64)
        mag = np.where(neg, ~u + _U64(1), u)  # |INT64_MIN| = 2**63 fits
    return _right_aligned(_groups(mag, _ngroups_for(mag.max(initial=0))), neg, None, 0, sep)


def _fraction_tail(f: np.ndarray, decimals: int) -> tuple[list[np.ndarray], int]:
    """The words of ``.`` and the ``decimals`` digits of the integers f (0 <= f < 10**decimals),
    and the length."""
    fgroups = -(-decimals // 4)
    fwords = _group_words(_groups(f, fgroups))
    skip = 4 * fgroups - decimals  # leading zeros of the rendering that are not decimals
    tail = _shift_bytes(fwords, 1 - skip, (decimals + 1 + 7) // 8)  # room for the point at byte 0
    if skip:
        tail[0] &= ~_U64(0xFF)
    tail[0] |= _U64(_DOT)
    return tail, decimals + 1


def _render_nanoseconds(col: Column, ns: np.ndarray, sep: int) -> list[np.ndarray]:
    neg = ns < 0
    magnitude = np.where(neg, -(ns + 1), ns).astype(np.uint64) + neg  # |ns|, INT64_MIN included
    whole, fraction = np.divmod(magnitude, np.uint64(_NS_PER_S))
    tail, tail_len = _fraction_tail(fraction.astype(np.int64), 9)
    return _right_aligned(
        _groups(whole, _ngroups_for(whole.max(initial=0))), neg, tail, tail_len, sep
    )


# ---------------------------------------------------------------------------- label fields
@cache
def _label_words(labels: tuple[str, ...], sep: int) -> list[np.ndarray]:
    """Word j of the separator followed by '' (row 0: missing) or a label."""
    texts = [bytes([sep])] + [bytes([sep]) + label.encode("ascii") for label in labels]
    nw = (max(map(len, texts)) + 7) // 8
    table = np.zeros((len(texts), 8 * nw), dtype=np.uint8)
    for i, t in enumerate(texts):
        table[i, : len(t)] = np.frombuffer(t, dtype=np.uint8)
    return _words_of(table)


def _render_category(col: Column, index: np.ndarray, sep: int) -> list[np.ndarray]:
    index = index + 1
    return [np.take(t, index) for t in _label_words(col.options["labels"], sep)]


_RENDER = {
    "real": _render_real,
    "integer": _render_integer,
    "category": _render_category,
    "nanoseconds": _render_nanoseconds,
}


# ---------------------------------------------------------------------------------- tables
# A column is rendered once per run of equal values when its runs are at least this long on
# average (measured): a real field costs ~80-160 ns to render, an integer ~20-110 ns,
# repeating one of its words ~1.5 ns plus ~5 ns per row for the index of the runs; a label is
# itself one table lookup. Looking for the runs costs ~1 ns per row.
_RUN_ROWS_THAT_PAY = {
    "real": 1.5,
    "nanoseconds": 1.5,
    "integer": 2.0,
    "category": math.inf,
}


def _masked(words: list) -> list[np.ndarray]:
    """A rendering's words with its (word, mask) pairs applied."""
    return [w[0] & w[1] if isinstance(w, tuple) else w for w in words]


def _words_by_runs(
    col: Column, values: np.ndarray, sep: int, changed: np.ndarray
) -> list[np.ndarray]:
    """The words of the fields of ``values``, rendered once per run of equal values and repeated
    down the run (``changed[i]``: value i + 1 starts a run)."""
    run_of_row = np.zeros(len(values), dtype=np.intp)
    np.cumsum(changed, out=run_of_row[1:])
    heads = np.concatenate(([0], np.flatnonzero(changed) + 1))
    return [w[run_of_row] for w in _masked(_RENDER[col.kind](col, values[heads], sep))]


def _field_texts(columns: list[Column], seps: list[int], row: int) -> list[bytes]:
    """Each column's field (separator included) in row ``row``; one rendering per kind of field."""
    kinds: dict[tuple, list[int]] = {}
    for i, (col, sep) in enumerate(zip(columns, seps)):
        kinds.setdefault((col.kind, col.values.dtype.str, sep, *col.options.items()), []).append(i)
    texts = [b""] * len(columns)
    for same in kinds.values():
        first = columns[same[0]]
        values = np.concatenate([columns[i].values[row : row + 1] for i in same])
        fields = np.stack(_masked(_RENDER[first.kind](first, values, seps[same[0]])), axis=1)
        for i, field in zip(same, fields):
            texts[i] = field.tobytes().replace(b"\0", b"")
    return texts


def _chunk_words(columns: list[Column], seps: list[int], start: int, stop: int) -> list:
    """The words of rows start..stop, field after field: an array (or a (word, mask) pair) per
    word of a column that varies, rendered once per run of equal values when its runs are long;
    the fields of adjacent columns constant over these rows are joined into np.uint64 scalars."""
    parts: list[list | None] = []  # per column: its words, None when constant
    for col, sep in zip(columns, seps):
        values = col.values[start:stop]
        bits = (
            values.view(np.int64) if values.dtype.kind == "f" else values
        )  # bit for bit: -0.0 is not 0.0
        changed = bits[1:] != bits[:-1]
        runs = 1 + np.count_nonzero(changed)
        if runs == 1:
            parts.append(None)
        elif runs * _RUN_ROWS_THAT_PAY[col.kind] <= len(values):
            parts.append(_words_by_runs(col, values, sep, changed))
        else:
            parts.append(_RENDER[col.kind](col, values, sep))
    constant = [i for i, part in enumerate(parts) if part is None]
    texts = iter(_field_texts([columns[i] for i in constant], [seps[i] for i in constant], start))
    words, literal = [], b""
    for part in parts + [[]]:  # the empty part ends a last literal
        if part is None:
            literal += next(texts)
            continue
        if literal:
            words += list(
                np.frombuffer(literal.ljust(-(-len(literal) // 8) * 8, b"\0"), dtype=np.uint64)
            )
            literal = b""
        words += part
    return words


def format_rows(columns: Sequence[Column]) -> bytes:
    """CSV text of the rows of equal-length columns: fields joined by ``,``, every row ended
    by ``\\n`` (``b""`` for zero rows). ValueError when the lengths differ or there is no
    column."""
    columns = list(columns)
    if not columns:
        raise ValueError("format_rows needs at least one column")
    for i, col in enumerate(columns):
        if not isinstance(col, Column):
            raise TypeError(
                f"column {i} is not a Column"
                " (make it with integer(), real(), nanoseconds(), boolean() or category())"
            )
    n = len(columns[0])
    for i, col in enumerate(columns):
        if len(col) != n:
            raise ValueError(
                f"column {i} {col.name!r} has {len(col)} values,"
                f" column 0 {columns[0].name!r} has {n}"
            )
    if n == 0:
        return b""
    seps = [_NEWLINE] + [_COMMA] * (len(columns) - 1)  # a field's separator leads it
    pieces = []
    matrix = None  # reused from block to block: fresh large arrays cost page faults
    for start in range(0, n, _CHUNK):
        stop = min(n, start + _CHUNK)
        words = _chunk_words(columns, seps, start, stop)
        width = len(words)
        if matrix is None or matrix.size < _BLOCK * width:
            matrix = np.empty(_BLOCK * width * 5 // 4, dtype=np.uint64)
        largest = matrix[: min(stop - start, _BLOCK) * width].reshape(
            -1, width
        )  # every block is a top part of it
        varying = []
        for j, w in enumerate(words):
            if isinstance(w, np.uint64):
                largest[:, j] = w  # stored once for all the blocks of the chunk
            else:
                varying.append((j, w))
        for b0 in range(0, stop - start, _BLOCK):  # blocks of rows small enough to stay in cache
            b1 = min(stop - start, b0 + _BLOCK)
            block = largest[: b1 - b0]
            for j, w in varying:
                if isinstance(w, tuple):  # (word, mask)
                    np.bitwise_and(w[0][b0:b1], w[1][b0:b1], out=block[:, j])
                else:
                    block[:, j] = w[b0:b1]
            pieces.append(block.tobytes().translate(None, b"\0"))
    pieces[0] = pieces[0][1:]  # the first row has no previous one to end
    pieces.append(b"\n")
    return b"".join(pieces)


_CONSTRUCTORS = {
    "integer": integer,
    "real": real,
    "nanoseconds": nanoseconds,
    "boolean": boolean,
    "category": category,
}


def cell_text(kind, value, **options) -> str:
    """The text of one value exactly as :func:`format_rows` writes it in a column of that kind.

    ``kind``: a constructor (``real``) or its name (``"real"``); options as the constructor's,
    e.g. ``cell_text("real", 0.1)``, ``cell_text(category, 1, labels=("OK", "STALE"))``."""
    make = _CONSTRUCTORS.get(kind) if isinstance(kind, str) else kind
    if make not in _CONSTRUCTORS.values():
        raise ValueError(f"unknown column kind {kind!r}")
    return format_rows([make([value], **options)])[:-1].decode("ascii")
