"""The planning stage of a run: the plan into a run folder (:mod:`kite_exudyn.plan.stage`), the planning model identified on the
kite that flies (:mod:`kite_exudyn.plan.identification`), the planner's recording (:mod:`kite_exudyn.plan.recording`) and figures
(:mod:`kite_exudyn.plan.figures`: the paper's fig. 2, the crosswind plan). The optimiser itself is the sibling package :mod:`optim`.
"""
