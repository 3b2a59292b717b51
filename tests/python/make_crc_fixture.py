"""Writes tests/fixtures/parquet-crc/episodes.parquet: the trajectories of
tests/fixtures/labels-small/episodes.parquet rewritten by pyarrow with a CRC-32 in every page
header. parquet-rs (the writer mwm-pipe uses) writes no page checksums, so this file is how
tests/parquet_damage.rs checks that mwm-pipe verifies them when a file has them.

Run from the repository root: python3 tests/python/make_crc_fixture.py (needs pyarrow).
"""

import pyarrow.parquet as pq

SOURCE = "tests/fixtures/labels-small/episodes.parquet"
OUT = "tests/fixtures/parquet-crc/episodes.parquet"

table = pq.read_table(SOURCE)
pq.write_table(
    table,
    OUT,
    compression="snappy",
    # Several pages per column, so a flipped byte usually lands in one page among many.
    data_page_size=4096,
    write_page_checksum=True,
)
meta = pq.ParquetFile(OUT).metadata
print(f"{OUT}: {meta.num_rows} rows, {meta.num_columns} columns, {meta.serialized_size} B footer")
