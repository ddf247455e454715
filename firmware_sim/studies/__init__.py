"""Studies of many landings, one leg's or a tripod's: the engine they fly through, the landing
table, the gain sweep, the envelope, robustness, the optimiser, the schedule comparison."""
