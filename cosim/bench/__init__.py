"""Every benchmark of the project, one module per `rss6 bench TARGET` (the table is in
rss6/bench.py); the native C loops they time are core.c and bus_codec.c. See
docs/architecture.md."""
