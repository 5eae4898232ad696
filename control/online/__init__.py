"""Online identification while ``control run`` runs (docs/how-it-works/online-identification.md).

- :mod:`.identification`: the runner's side: records handed to the estimator, significant changes taken;
- :mod:`.estimation`: the estimating side (causal accelerations, the recursive estimator, verdicts);
- :mod:`.process`: that side in a process of its own, fed through a shared ring;
- :mod:`.phantom_motion`: what a payload switch takes back (the motion the unidentified weight drove).

The estimator itself is identification (:mod:`ident.online`, :mod:`ident.verdicts`); this folder runs it in the loop.
"""
