"""Vectorised CSV tables (squeal_ros.offline.table_format) against Python's own formatting."""

import csv
import io
import math
from decimal import Decimal

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from squeal_ros.offline import table_format
from squeal_ros.offline.table_format import (
    boolean,
    category,
    cell_text,
    format_rows,
    integer,
    nanoseconds,
    real,
)

NAN, INF = float("nan"), float("inf")


def lines(columns) -> list[str]:
    text = format_rows(columns).decode("ascii")
    assert text.endswith("\n")
    return text[:-1].split("\n")


def percent_g(x: float, digits: int = 12) -> str:
    return "" if math.isnan(x) else "%.*g" % (digits, x)


def seconds_text(ns: int) -> str:
    """Integer nanoseconds as seconds with nine decimals, by integer arithmetic."""
    whole, fraction = divmod(abs(ns), 10**9)
    return f"{'-' if ns < 0 else ''}{whole}.{fraction:09d}"


EDGE_REALS = (
    [
        0.0,
        -0.0,
        1.0,
        -1.0,
        0.1,
        -0.1,
        1 / 3,
        -2 / 3,
        12.5,
        -3.25,
        100.0,
        1234.5678,
        9.9999999999995,
        9.99999999999949,
        -9.9999999999995,
        99999999999.95,
        0.99999999999995,  # round up to 10, 1e11, 1
        5e-324,
        -5e-324,
        2.2250738585072014e-308,
        2.225073858507201e-308,
        1e-300,
        1.7976931348623157e308,
        -1.7976931348623157e308,
        1e-5,
        1e-4,
        0.00001,
        0.0001,
        9.99999999999995e-5,
        9.9999999999994e-5,
        1.23456789012e-5,
        0.000123456789012,
        1e11,
        1e12,
        99999999999.9,
        999999999999.0,
        999999999999.5,
        999999999999.4,
        123456789012.0,
        1234567890123.0,
        123456789012.5,
        123456789013.5,
        0.5,
        1.5,
        2.5,
        1e15,
        1e16,
        2.0**53,
        2.0**63,
        2.0**64,
        1e22,
        1e23,
        1e-22,
        1e-23,
        1780300800.123456789,
        INF,
        -INF,
        NAN,
        -NAN,
    ]
    + [10.0**k for k in range(-323, 309)]
    + [-(10.0**k) for k in range(-20, 20)]
    + [math.nextafter(10.0**k, 0) for k in range(-30, 30)]
)


@pytest.mark.parametrize("digits", [12, 1, 2, 6, 11, 13, 15])
def test_real_fields_are_python_percent_g_on_edge_values(digits):
    assert lines([real(EDGE_REALS, digits=digits)]) == [percent_g(x, digits) for x in EDGE_REALS]


def test_real_spells_out_zero_signs_and_non_finite_values():
    assert lines([real([0.0, -0.0, INF, -INF, NAN, 9.9999999999995, 1e-5, 1e-4, 1e11, 1e12])]) == [
        "0",
        "-0",
        "inf",
        "-inf",
        "",
        "10",
        "1e-05",
        "0.0001",
        "100000000000",
        "1e+12",
    ]


def test_real_fields_match_percent_g_on_random_bit_patterns_and_decimal_ties():
    rng = np.random.default_rng(20260601)
    bits = rng.integers(0, 2**63, size=60_000, dtype=np.int64).view(
        np.float64
    )  # every exponent, NaN and inf included
    bits = np.where(rng.random(bits.size) < 0.5, -bits, bits)
    ties = (
        (2 * rng.integers(10**11, 10**12, 20_000) + 1) / 2.0 * 10.0 ** rng.integers(-3, 25, 20_000)
    )
    dyadic = np.ldexp(
        rng.integers(1, 2**24, 20_000).astype(float), rng.integers(-40, 60, 20_000)
    )  # short decimals: exact halves
    values = np.concatenate([bits, ties, np.nextafter(ties, 0), np.nextafter(ties, INF), dyadic])
    for digits in (12, 3, 15):
        got = lines([real(values, digits=digits)])
        bad = [(x, g) for x, g in zip(values.tolist(), got) if g != percent_g(x, digits)]
        assert not bad, (digits, len(bad), bad[:5])


def test_far_exponents_settled_by_exact_fractions_match_too(monkeypatch):
    monkeypatch.setattr(
        table_format, "_FAR_UNSURE", 1.0
    )  # every decision of the double-double path is redone exactly
    rng = np.random.default_rng(5)
    values = np.concatenate(
        [
            10.0 ** rng.uniform(-300, -12, 300),
            10.0 ** rng.uniform(35, 300, 300),
            [5e-324, 1.7976931348623157e308],
        ]
    )
    assert lines([real(values)]) == [percent_g(x) for x in values.tolist()]


@settings(max_examples=400, deadline=None)
@given(st.floats(allow_nan=False, allow_infinity=False), st.integers(1, 15))
def test_real_text_reads_back_within_half_a_unit_of_the_last_digit(x, digits):
    text = cell_text(real, x, digits=digits)
    assert text == percent_g(x, digits)
    assert len(text.replace("-", "").replace(".", "").split("e")[0].lstrip("0")) <= digits
    if x == 0:
        assert text == ("-0" if math.copysign(1.0, x) < 0 else "0")
        return
    unit = Decimal(10) ** (
        Decimal(text).adjusted() - digits + 1
    )  # one unit of the last digit written
    assert abs(Decimal(text) - Decimal(x)) <= unit / 2  # correctly rounded (exact arithmetic)
    back = float(text)
    assert math.isinf(back) or abs(back - x) <= unit  # and reads back within one unit


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=50))
def test_a_column_of_floats_is_its_values_one_by_one(values):
    assert lines([real(values)]) == [percent_g(x) for x in values]


INTEGERS = [
    0,
    1,
    -1,
    9,
    10,
    -10,
    99,
    100,
    9999,
    10000,
    -99999,
    123456789,
    10**15,
    10**16 - 1,
    10**16,
    10**18,
    -(10**18),
    2**62,
    2**63 - 1,
    -(2**63) + 1,
    -(2**63),
]


def test_integers_are_python_str_over_the_whole_int64_range():
    rng = np.random.default_rng(3)
    values = np.concatenate(
        [
            np.array(INTEGERS, dtype=np.int64),
            rng.integers(-(2**63), 2**63 - 1, 20_000, dtype=np.int64, endpoint=True),
            rng.integers(-1000, 1000, 2_000),
        ]
    )
    assert lines([integer(values)]) == [str(v) for v in values.tolist()]
    small = np.array([0, 7, -3, 42], dtype=np.int8)
    assert lines([integer(small)]) == ["0", "7", "-3", "42"]
    huge = np.array([0, 2**64 - 1, 10**19, 2**63], dtype=np.uint64)
    assert lines([integer(huge)]) == ["0", str(2**64 - 1), str(10**19), str(2**63)]


@given(st.lists(st.integers(-(2**63), 2**63 - 1), min_size=1, max_size=40))
def test_any_int64_column_is_its_decimal_text(values):
    assert lines([integer(np.array(values, dtype=np.int64))]) == [str(v) for v in values]


def test_booleans_and_categories():
    assert lines(
        [
            boolean(np.array([-1, 0, 1, 1], dtype=np.int8)),
            category([2, -1, 0, 1], ["OK", "STALE", "0L3"]),
        ]
    ) == [",0L3", "false,", "true,OK", "true,STALE"]
    assert lines([boolean([True, False])]) == ["true", "false"]
    with pytest.raises(ValueError, match="-1, 0 or 1"):
        boolean([2])
    with pytest.raises(ValueError, match="outside -1..2"):
        category([3], ["OK", "STALE", "0L3"])
    for label in ("a,b", 'say "x"', "two\nlines", "\x00", "é"):
        with pytest.raises(ValueError, match="label"):
            category([0], [label])
    with pytest.raises(TypeError):
        category([0.5], ["OK"])


def test_rows_parse_back_field_for_field_and_match_cell_text(monkeypatch):
    monkeypatch.setattr(table_format, "_CHUNK", 7)  # many chunk boundaries
    monkeypatch.setattr(table_format, "_BLOCK", 3)  # and block boundaries within chunks
    rng = np.random.default_rng(11)
    n = 200
    stamps = 1780300800 * 10**9 + np.arange(n) * 10**7 + rng.integers(0, 10, n)  # ns
    speeds = np.where(
        rng.random(n) < 0.1, NAN, rng.standard_normal(n) * 10.0 ** rng.integers(-8, 14, n)
    )
    counts = rng.integers(-(2**40), 2**40, n)
    flags = rng.integers(-1, 2, n).astype(np.int8)
    status = rng.integers(-1, 3, n)
    labels = ("OK", "STALE", "0L3")
    columns = [
        nanoseconds(stamps),
        real(speeds, digits=12),
        integer(counts),
        boolean(flags),
        category(status, labels),
        real(-speeds, digits=4),
    ]
    text = format_rows(columns).decode("ascii")
    assert text.endswith("\n") and "\r" not in text and not text.startswith("\n")
    rows = list(csv.reader(io.StringIO(text)))
    assert len(rows) == n and all(len(row) == len(columns) for row in rows)
    for i, row in enumerate(rows):
        assert row == [
            cell_text(nanoseconds, stamps[i]),
            cell_text(real, speeds[i]),
            cell_text(integer, counts[i]),
            cell_text(boolean, flags[i]),
            cell_text(category, status[i], labels=labels),
            cell_text("real", -speeds[i], digits=4),
        ]
        assert (
            row[0] == seconds_text(int(stamps[i]))
            and row[1] == percent_g(speeds[i])
            and row[2] == str(counts[i])
        )
        assert (
            row[3] == ["", "false", "true"][flags[i] + 1]
            and row[4] == ("", *labels)[status[i] + 1]
        )


def test_a_table_longer_than_a_chunk_is_the_same_as_row_by_row():
    n = 3 * table_format._CHUNK + 5
    rng = np.random.default_rng(2)
    x = rng.standard_normal(n) * 1e3
    i = rng.integers(-5, 5, n)
    expected = "".join("%s,%d\n" % (percent_g(a), b) for a, b in zip(x.tolist(), i.tolist()))
    assert format_rows([real(x), integer(i)]).decode() == expected


def test_empty_tables_and_mismatched_columns():
    assert format_rows([real([])]) == b""
    empty = [real([]), integer([]), nanoseconds([]), boolean([]), category([], ["OK"])]
    assert format_rows(empty) == b""
    assert format_rows([real([1.5])]) == b"1.5\n"
    with pytest.raises(ValueError, match="at least one column"):
        format_rows([])
    with pytest.raises(ValueError, match="column 1 'speed' has 2 values, column 0 'stamp' has 3"):
        format_rows([nanoseconds([1, 2, 3], name="stamp"), real([1.0, 2.0], name="speed")])
    with pytest.raises(TypeError):
        format_rows([np.array([1.0])])
    with pytest.raises(ValueError, match="digits"):
        real([1.0], digits=16)
    with pytest.raises(TypeError):
        integer([1.5])
    with pytest.raises(ValueError, match="one-dimensional"):
        real(np.zeros((2, 2)))


def test_cell_text_is_the_table_text_of_one_value():
    assert cell_text("real", 0.1) == "0.1"
    assert cell_text(real, 1e-5) == "1e-05"
    assert cell_text("real", float("nan")) == ""
    assert cell_text("integer", -(2**63)) == "-9223372036854775808"
    assert cell_text("boolean", -1) == "" and cell_text("boolean", 1) == "true"
    assert cell_text(category, 1, labels=("OK", "STALE")) == "STALE"
    with pytest.raises(ValueError, match="unknown column kind"):
        cell_text("complex", 1.0)


# -- columns of repeated values: rendered once per run, constant neighbours joined into one literal
LABELS = ("OK", "STALE", "A_LABEL_LONGER_THAN_A_WORD")


def expected_rows(columns) -> list[str]:
    """Python's own text of each row of the columns."""

    def text(col, v):
        if col.kind == "real":
            return percent_g(v, col.options["digits"])
        if col.kind == "nanoseconds":
            return seconds_text(v)
        if col.kind == "integer":
            return str(v)
        return ("", *col.options["labels"])[v + 1]

    return [
        ",".join(text(col, v) for col, v in zip(columns, row))
        for row in zip(*(col.values.tolist() for col in columns))
    ]


def runs_of(pool, lengths) -> np.ndarray:
    """pool[0] repeated lengths[0] times, then pool[1] ..., cycling through the pool."""
    pool = np.asarray(pool)
    return np.repeat(pool[np.arange(len(lengths)) % len(pool)], lengths)


@pytest.mark.parametrize("chunk, block", [(7, 3), (16, 5), (64, 64), (None, None)])
def test_runs_crossing_chunks_and_blocks_are_the_values_one_by_one(monkeypatch, chunk, block):
    if chunk is not None:
        monkeypatch.setattr(table_format, "_CHUNK", chunk)
        monkeypatch.setattr(table_format, "_BLOCK", block)
    rng = np.random.default_rng(7)
    lengths = rng.integers(1, 30, 40)  # runs of 1..29 rows, 600 rows or so
    n = int(lengths.sum())
    reals = [
        0.0,
        -0.0,
        NAN,
        0.0,
        -NAN,
        INF,
        -INF,
        5e-324,
        -5e-324,
        1e-5,
        123456789012.5,
        0.1,
        1e300,
    ]
    columns = [
        real(
            runs_of(reals, lengths)
        ),  # zeros of both signs, NaN runs and infinities next to each other
        real(
            runs_of(rng.standard_normal(40) * 10.0 ** rng.integers(-20, 20, 40), lengths), digits=5
        ),
        nanoseconds(runs_of([1780300800123456789, 0, -1, -(2**63), 2**63 - 1, 2500], lengths)),
        integer(runs_of([0, -1, 2**63 - 1, -(2**63), 10**16, 7], lengths)),
        boolean(runs_of(np.array([-1, 0, 1], dtype=np.int8), lengths)),
        category(runs_of([2, -1, 0, 1], lengths), LABELS),
        real(np.full(n, 0.4)),  # constant columns: one literal with their neighbours
        integer(np.full(n, 256)),
        real(np.full(n, -0.1)),
        real(np.where(np.arange(n) % 2 == 0, 0.0, -0.0)),  # alternating: runs of one row
        real(runs_of([0.0, 1.0], rng.integers(1, 3, n))[:n]),  # runs of one or two rows
        integer(
            np.repeat(np.arange(n // 3 + 1), 3)[:n]
        ),  # changes every third row, like the inputs
    ]
    assert lines(columns) == expected_rows(columns)


@pytest.mark.parametrize("chunk", [5, 8, None])
def test_a_column_constant_but_for_its_first_or_last_row(monkeypatch, chunk):
    if chunk is not None:
        monkeypatch.setattr(table_format, "_CHUNK", chunk)
        monkeypatch.setattr(table_format, "_BLOCK", 3)
    n = 41
    last = np.full(n, 2.5)
    last[-1] = NAN
    first = np.full(n, -1)  # ns
    first[0] = 0
    flags = np.ones(n, dtype=np.int8)
    flags[-1] = 0
    counts = np.zeros(n, dtype=np.int64)
    counts[0] = -(2**63)
    columns = [
        real(last),
        nanoseconds(first),
        boolean(flags),
        integer(counts),
        category(np.r_[np.zeros(n - 1, int), 2], LABELS),
    ]
    assert lines(columns) == expected_rows(columns)


def test_constant_columns_of_one_kind_but_different_types_or_options():
    n = 20
    columns = [
        integer(np.full(n, -1)),
        integer(np.full(n, 2**64 - 1, dtype=np.uint64)),
        integer(np.full(n, -2)),  # uint64 among int64
        real(np.full(n, 1 / 3)),
        real(np.full(n, 1 / 3), digits=3),
        real(np.full(n, 1 / 3), digits=15),
        nanoseconds(np.full(n, 2_500_000_000)),
        nanoseconds(np.full(n, -5)),
        category(np.full(n, 1), LABELS),
        category(np.full(n, 1), ("X", "Y")),
        boolean(np.full(n, -1, dtype=np.int8)),
    ]
    assert (
        lines(columns)
        == [
            f"-1,{2**64 - 1},-2,0.333333333333,0.333,0.333333333333333,"
            "2.500000000,-0.000000005,STALE,Y,"
        ]
        * n
    )
    assert (
        lines(columns[1:2]) == [str(2**64 - 1)] * n
    )  # a table of constants only: the first field leads with the newline


def test_single_rows_and_all_constant_tables(monkeypatch):
    assert format_rows([real([-0.0]), integer([0]), boolean([1])]) == b"-0,0,true\n"
    assert (
        format_rows([category([-1], LABELS), category([-1], LABELS)]) == b",\n"
    )  # empty fields only
    monkeypatch.setattr(
        table_format, "_CHUNK", 1
    )  # every row a chunk of its own: every column constant
    values = [0.0, -0.0, NAN, 1e-5, -INF, 1.5]
    assert lines([real(values), nanoseconds(np.arange(6) - 3), integer(range(6))]) == [
        ",".join([percent_g(x), seconds_text(i - 3), str(i)]) for i, x in enumerate(values)
    ]


@settings(max_examples=150, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.sampled_from(
                [0.0, -0.0, NAN, INF, -INF, 1.0, -1.0, 0.1, 5e-324, 1e18, 123456789012.5]
            ),
            st.integers(1, 6),
        ),
        min_size=1,
        max_size=30,
    ),
    st.integers(1, 9),
    st.integers(1, 4),
)
def test_any_run_structure_is_the_values_one_by_one(runs, chunk, block):
    values = [x for x, length in runs for _ in range(length)]
    original = table_format._CHUNK, table_format._BLOCK
    table_format._CHUNK, table_format._BLOCK = chunk, block
    try:
        columns = [
            real(values),
            nanoseconds(np.nan_to_num(values, posinf=9e18, neginf=-9e18).astype(np.int64)),
            integer(np.sign(np.nan_to_num(values)).astype(int)),
            real(values, digits=3),
        ]
        assert lines(columns) == expected_rows(columns)
    finally:
        table_format._CHUNK, table_format._BLOCK = original


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(-(2**63), 2**63 - 1), min_size=1, max_size=40), st.integers(0, 2))
def test_nanoseconds_are_written_exactly(values, repeats):
    column = np.repeat(np.array(values, dtype=np.int64), repeats + 1)  # runs too
    assert lines([nanoseconds(column)]) == [seconds_text(int(v)) for v in column]


def test_nanoseconds_of_a_bag_stamp():
    assert cell_text("nanoseconds", 1780300800002000093) == "1780300800.002000093"
    assert cell_text("nanoseconds", 1780300800002000000) == "1780300800.002000000"
    with pytest.raises(ValueError, match="int64"):
        nanoseconds(np.array([2**63], dtype=np.uint64))
