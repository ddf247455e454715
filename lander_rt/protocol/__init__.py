"""The CAN protocol of one leg: frames defined once in ``lander.dbc``.

``codec`` turns frames into physical values and back (precompiled from the DBC,
E2E-protected), ``e2e`` is AUTOSAR E2E Profile 1, ``acceptance`` names why a received
frame is rejected and counts it, ``busload`` is the worst-case bus load of the DBC's
cyclic frames.
"""
