"""Jobs that chain the other run kinds: the main job (:mod:`kite_exudyn.jobs.main`: plan, fly 1 and N cycles, compare with the
paper), the crosswind job (:mod:`kite_exudyn.jobs.crosswind`) and the figures of any run folder (:mod:`kite_exudyn.jobs.figures`).
"""
