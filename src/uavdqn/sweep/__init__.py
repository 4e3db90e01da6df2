"""Many seeds and settings: ``uavdqn sweep`` on Ray Tune (:mod:`uavdqn.sweep.tune`), and the
statistics that summarise them (:mod:`uavdqn.sweep.stats`)."""
