"""The planning stage of a run: the plan into a run folder (:mod:`.stage`), the planning model identified on the
kite that flies (:mod:`.identification`), the planner's recording (:mod:`.recording`) and figures
(:mod:`.figures`: the paper's fig. 2, the crosswind plan). The optimiser itself is the sibling package :mod:`optim`.
"""
