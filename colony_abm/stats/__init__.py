"""Statistics for batch results: survival curves, proportions, regression, bootstrap."""
