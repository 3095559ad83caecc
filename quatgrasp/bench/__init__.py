"""`quatgrasp bench`: every optimiser on test functions over SO(3) with known maxima, side by side."""
