"""The CAN protocol of one leg: frames defined once in ``lander.dbc``.

``codec`` turns frames into physical values and back (precompiled from the DBC,
E2E-protected), ``e2e`` is AUTOSAR E2E Profile 1, ``acceptance`` the one rule by which
a receiver accepts a frame, ``rejection`` why one is rejected and the counts, ``busload`` the
worst-case bus load of the DBC's cyclic frames.
"""
