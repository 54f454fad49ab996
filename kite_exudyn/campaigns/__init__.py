"""Monte-Carlo campaigns: many gusty flights over seeds and swept parameters (:mod:`.campaign`), their recording
(:mod:`.recording`) and figures (:mod:`.figures`).
"""
