"""The course's own commands (called by the Makefile): tests, benchmarks, notebook execution, exercises."""
