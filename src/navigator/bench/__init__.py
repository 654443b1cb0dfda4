"""Performance and course benchmarks; each returns its numbers and prints nothing."""
