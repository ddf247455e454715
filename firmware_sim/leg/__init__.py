"""The single leg's landings: scenario files, the in-process lockstep landing, its record and
verdict, its figures."""
