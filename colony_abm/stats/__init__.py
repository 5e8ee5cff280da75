"""Statistics for batch results: survival curves, proportions, Firth's regression, power, bootstrap."""
