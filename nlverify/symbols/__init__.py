"""Names, the time symbol, the safe printer and the safe parser of the spec's expression language."""
