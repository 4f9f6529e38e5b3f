"""The formats and default resolution of every figure the package writes, in a module that
imports nothing: the CLI lists them in ``--help`` without loading matplotlib
(``plotting`` draws and writes the figures)."""

FORMATS = ("png", "pdf", "svg")
DPI = 150
DPI_RANGE = (20, 1200)   # beyond 1200 dpi a raster figure takes gigabytes
