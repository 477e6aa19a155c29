"""Command-line entry points; the executables in scripts/ call main() of these modules."""
