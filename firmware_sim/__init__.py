"""firmware_sim: the ground side of lander_rt (the world around the flight software).

Its rooms, lowest first: the shared base (``verdicts``, ``plotting``, ``run_folder``), ``plant``
(the true landers and their ground in C, module ``_plant``), ``leg`` and ``tripod`` (each kind's
scenarios, landings and figures), ``studies`` (the engine and every study of many landings) and
``emulator`` (the plant behind a CAN bus, the fault injector, the soak), ``cli`` (the
subcommands and a run's outputs). It imports the flight side (lander_rt); never the reverse.
"""
