"""Monte-Carlo campaigns: many gusty flights over seeds and swept parameters (:mod:`kite_exudyn.campaigns.campaign`), their recording
(:mod:`kite_exudyn.campaigns.recording`) and figures (:mod:`kite_exudyn.campaigns.figures`).
"""
