"""Fuzzers (issue 5): ``fuzz_mcap`` mutates MCAP recordings."""
