"""Force control: the Fuzzy-PI controller (eqs 23-26, Table 3) and a simulated contact run."""
