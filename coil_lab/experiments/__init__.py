"""The paper's experiments: sweeps, statistics, tables and figures."""
