"""Jobs that chain the other run kinds: the main job (:mod:`.main`: plan, fly 1 and N cycles, compare with the
paper), the crosswind job (:mod:`.crosswind`) and the figures of any run folder (:mod:`.figures`).
"""
