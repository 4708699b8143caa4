#!/usr/bin/env python3
"""The summary tables of docs/eval_results.md and README's Evaluation from
`convoi eval` output (eval.json), mean ± std over seeds:

    scripts/summarize-eval.py ANNOTATOR_DIR [GPT4V_DIR NO_MMVM_DIR NO_CBP_DIR]

ANNOTATOR_DIR is a run of every method with the annotator; the three others
are the error-model runs of docs/eval_results.md's commands."""
import json, statistics as st, sys
if len(sys.argv) not in (2, 5):
    sys.exit(__doc__)
def load(p): return json.load(open(p))
def agg(runs):
    by={}
    for r in runs: by.setdefault((r['scenario'],r['method']),[]).append(r)
    return by
def ms(xs,fmt="{:.2f}"):
    xs=[x for x in xs if x is not None]
    if not xs: return "–"
    m=st.mean(xs); s=st.stdev(xs) if len(xs)>1 else 0.0
    return (fmt+" ± "+fmt).format(m,s)
annot=agg(load(sys.argv[1] + '/eval.json'))
scen=[]
for (s,m) in annot:
    if s not in scen: scen.append(s)
methods=['convoi','dwa','no_mmvm','no_cbp','no_extrapolation']
names={'convoi':'CoNVOI','dwa':'DWA','no_mmvm':'w/o MMVM','no_cbp':'w/o CbP','no_extrapolation':'w/o extrap.'}
print("| scenario | "+" | ".join(names[m] for m in methods)+" |")
print("|---|"+"---|"*len(methods))
tot={m:[0,0] for m in methods}
for s in scen:
    row=[]
    for m in methods:
        rs=annot.get((s,m),[])
        b=sum(1 for r in rs if r['behaved']); tot[m][0]+=b; tot[m][1]+=len(rs)
        row.append(f"{b}/{len(rs)}")
    print(f"| {s} | "+" | ".join(row)+" |")
print("| **all** | "+" | ".join(f"**{tot[m][0]}/{tot[m][1]}**" for m in methods)+" |")
print()
print("| scenario | CoNVOI Fréchet (m) | DWA Fréchet (m) | CoNVOI queries/m | w/o extrap. queries/m | CoNVOI turns | CoNVOI goal | DWA goal |")
print("|---|---|---|---|---|---|---|---|")
for s in scen:
    c=annot[(s,'convoi')]; d=annot[(s,'dwa')]; n=annot[(s,'no_extrapolation')]
    print(f"| {s} | {ms([r['frechet'] for r in c],'{:.3f}')} | {ms([r['frechet'] for r in d],'{:.3f}')} | {ms([r['queries_per_metre'] for r in c],'{:.3f}')} | {ms([r['queries_per_metre'] for r in n],'{:.3f}')} | {ms([r['turns'] for r in c])} | {sum(r['reached_goal'] for r in c)}/{len(c)} | {sum(r['reached_goal'] for r in d)}/{len(d)} |")
profiles = [('gpt4v', ['convoi', 'no_extrapolation']), ('no-mmvm', ['no_mmvm']), ('no-cbp', ['no_cbp'])]
for (prof, meths), d in zip(profiles, sys.argv[2:]):
    path = d + '/eval.json'
    e = agg(load(path))
    print(f"\n#### error model {prof}\n")
    print("| scenario | method | behaved | % unacceptable | inference (s) | failed / queries | goal |")
    print("|---|---|---|---|---|---|---|")
    for s in scen:
        for m in meths:
            rs=e.get((s,m),[])
            if not rs: continue
            print(f"| {s} | {names[m]} | {sum(r['behaved'] for r in rs)}/{len(rs)} | {ms([None if r['unacceptable_paths'] is None else 100*r['unacceptable_paths'] for r in rs],'{:.1f}')} | {ms([r['inference_time'] for r in rs])} | {sum(r['failed_queries'] for r in rs)} / {sum(r['queries'] for r in rs)} | {sum(r['reached_goal'] for r in rs)}/{len(rs)} |")
