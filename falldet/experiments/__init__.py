"""The application layer: the typed config schema, the jobs and experiment runners, the
reports and the sweep callback. Depends on :mod:`falldet.learn`, :mod:`falldet.data`
(and through it :mod:`falldet.sim`).
"""
