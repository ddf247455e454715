"""The tripod's landings: scenario files, the lockstep landing in C, its record and verdict, its
figures."""
