"""Perception (paper §II-B, §II-D eq. 4–5): line and corner features of a laser scan
(:mod:`.features`), doorways in their three dispositions (:mod:`.doorway`), and real SICK
logs in CARMEN format (:mod:`.carmen`)."""
