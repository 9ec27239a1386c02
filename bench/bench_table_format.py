#!/usr/bin/env python3
"""CSV formatting (squeal_ros.offline.table_format.format_rows) of replay tables (figures only).

The tables are those the offline replay writes: ``--seconds`` of the generated bag of
bench_replay.py (alpha, speed, load at 100 Hz) are replayed once and the columns handed to
``format_rows`` are kept, then cut to calls of ``--rows`` rows (the replay formats 16384 rows
and a few at a time). Their run structure is the real one: the inputs change every third row,
lateral_offset, mu_s, gamma, the counts and risk_samples are constant, status, unstable,
risk and mode change rarely, stamps, margin and growth rates change on every row. Also timed:
one column of all-distinct reals (the case where looking for runs cannot pay) and the cost of
looking for the runs alone.

With ``--against PATH`` another copy of table_format.py (e.g. an older version kept outside
the repository) is timed too, interleaved call by call, and its output must be byte-identical.
Median and fastest of ``--repeats`` calls, in us per row. The replay runs in this process first,
which matters: glibc returns the freed temporaries of a fresh process to the kernel and it pays
page faults for them again (~25% slower), while in a process that has freed large arrays (the
replay) its dynamic mmap threshold has risen and they are reused.

    taskset -c 1 python bench/bench_table_format.py [--against OLD.py] [--rows 16384]
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import bench_replay  # noqa: E402

from squeal_ros.offline import replay, table_format  # noqa: E402


def replay_tables(seconds: float) -> list[list[table_format.Column]]:
    """The column lists the replay of a generated bag hands to format_rows."""
    tables = []
    original = replay.format_rows

    def keep(columns):
        tables.append(list(columns))
        return original(columns)

    replay.format_rows = keep
    try:
        with tempfile.TemporaryDirectory() as folder:
            folder = Path(folder)
            bench_replay.make_bag(folder / "bag", seconds)
            (folder / "params.yaml").write_text(bench_replay.PARAMS)
            bench_replay.full_replay(folder / "bag", folder / "params.yaml", folder / "out")
    finally:
        replay.format_rows = original
    return tables


def load_module(path: str):
    spec = importlib.util.spec_from_file_location("table_format_against", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def us_per_row(module, columns: list[table_format.Column]) -> tuple[float, bytes]:
    """One call of ``module.format_rows`` on the columns (rebuilt as that module's Columns)."""
    own = [module.Column(col.kind, col.values, col.name, **col.options) for col in columns]
    start = time.perf_counter()
    text = module.format_rows(own)
    return (time.perf_counter() - start) / len(columns[0]) * 1e6, text


def pyarrow_us_per_row(columns: list[table_format.Column]) -> float:
    """The same table through pyarrow.csv.write_csv (shortest round-trip floats, NaN empty,
    categories as dictionary arrays, booleans as nullable bool): conversion included."""
    import io

    import pyarrow as pa
    import pyarrow.csv as pacsv

    start = time.perf_counter()
    arrays = []
    for col in columns:
        if col.kind == "category":
            index = col.values
            labels = pa.array(col.options["labels"])
            arrays.append(
                pa.DictionaryArray.from_arrays(
                    pa.array(index, mask=index < 0, type=pa.int32()), labels
                )
            )
        elif col.kind == "real":
            arrays.append(pa.array(col.values, from_pandas=True))  # NaN -> null (empty field)
        else:
            arrays.append(pa.array(col.values))
    table = pa.Table.from_arrays(arrays, names=[f"c{k}" for k in range(len(arrays))])
    sink = io.BytesIO()
    pacsv.write_csv(table, sink, pacsv.WriteOptions(include_header=False, quoting_style="none"))
    return (time.perf_counter() - start) / len(columns[0]) * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--seconds",
        type=float,
        default=300.0,
        help="length of the generated bag replayed for the tables",
    )
    parser.add_argument("--rows", type=int, default=16384, help="rows per format_rows call")
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument(
        "--against", metavar="PATH", help="another table_format.py to time side by side"
    )
    args = parser.parse_args()
    modules = {"this": table_format}
    if args.against:
        modules["against"] = load_module(args.against)
    tables = [
        [
            table_format.Column(col.kind, col.values[: args.rows], col.name, **col.options)
            for col in table
        ]
        for table in replay_tables(args.seconds)
        if len(table[0]) >= args.rows
    ]
    distinct = [table_format.real(np.random.default_rng(0).standard_normal(args.rows) * 1e3)]
    print(
        f"{len(tables)} replay tables of {len(tables[0])} columns, {args.rows} rows per call, "
        f"{args.repeats} calls each"
    )
    for label, cases in (("replay table", tables), ("all-distinct reals", [distinct])):
        seconds = {name: [] for name in modules}
        for k in range(args.repeats):
            columns = cases[k % len(cases)]
            texts = {}
            for name in list(modules) if k % 2 else list(modules)[::-1]:
                elapsed, texts[name] = us_per_row(modules[name], columns)
                seconds[name].append(elapsed)
            if len(set(texts.values())) != 1:
                raise SystemExit(f"{label}: the outputs differ")
        print(
            f"  {label:18s}  "
            + "   ".join(
                f"{name}: median {np.median(v):.3f} us/row (fastest {min(v):.3f})"
                for name, v in seconds.items()
            )
        )
        arrow = [pyarrow_us_per_row(cases[k % len(cases)]) for k in range(args.repeats)]
        print(
            f"  {label:18s}  pyarrow.csv.write_csv: median {np.median(arrow):.3f} us/row "
            f"(fastest {min(arrow):.3f})"
        )
    values = distinct[0].values
    start = time.perf_counter()
    for _ in range(args.repeats):
        bits = values.view(np.int64)
        np.count_nonzero(bits[1:] != bits[:-1])
    print(
        "  looking for runs in one column: "
        f"{(time.perf_counter() - start) / args.repeats / args.rows * 1e9:.2f} ns/row"
    )


if __name__ == "__main__":
    main()
