"""Reports: tables, plots, image grids, videos."""
