"""The plant behind a CAN bus: one leg's (``bus_plant``), the tripod's behind three, the fault
injector and the fault soak."""
