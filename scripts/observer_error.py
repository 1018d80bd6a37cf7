#!/usr/bin/env python3
"""The error of tau_msr against the true tau_ext in a scene's CSV (docs/robustness.md).

Usage: python3 scripts/observer_error.py RUN.csv [...]

e_k = tau_msr_k - tau_ext_{k-1} over all joints (the residual of step k is computed from the
data up to step k-1; tau_ext_{k-1} is the ideal sensor's reference). Prints, for the whole
run, off contact (neither row in contact) and the steady contact (in contact for >= 100
rows): the peak |e| and the RMS of e (N·m).
"""
import csv, math, sys
for path in sys.argv[1:]:
    r = list(csv.DictReader(open(path)))
    n = sum(1 for c in r[0] if c.startswith('tau_ext'))
    acc = {w: [0.0, 0.0, 0] for w in ('all', 'off', 'steady')}
    since = None
    for k in range(1, len(r)):
        on = r[k]['contact_active'] == '1'
        since = (since if since is not None else k) if on else None
        groups = ['all']
        if not on and r[k-1]['contact_active'] == '0': groups.append('off')
        if on and k - since >= 100: groups.append('steady')
        for i in range(1, n + 1):
            e = abs(float(r[k]['tau_msr%d' % i]) - float(r[k-1]['tau_ext%d' % i]))
            for g in groups:
                a = acc[g]; a[0] = max(a[0], e); a[1] += e * e; a[2] += 1
    print(path, '  '.join(f"{g}: peak {a[0]:.4f} RMS {math.sqrt(a[1]/max(a[2],1)):.4f}" for g, a in acc.items()))
