"""Reading and writing: log readers (MCAP, CSV), Parquet tables, atomic outputs."""
