"""Benchmarks of the EH stack: each module's ``main()`` prints a table and asserts nothing."""
