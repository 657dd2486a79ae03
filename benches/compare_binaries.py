"""Two ltl-twin binaries side by side on the paper's tasks, runs alternating (the machine is shared: compare ratios).

    python3 benches/compare_binaries.py OLD NEW [REPS=2] [EPISODES=8]

For each task: the wall time of `run --no-record` and of `run --out` (a recording), and the episodes per minute
of `batch --episodes EPISODES` on 1 and 2 threads; medians over REPS, each rep alternating which binary goes first.
Build OLD from an earlier commit (`git worktree add /tmp/old REV && cargo build --release` there) to measure a
change. Writes only under the system's temporary folder, and removes what it wrote.
"""
import json, subprocess, sys, os, statistics, shutil, tempfile
bins = {'old': os.path.abspath(sys.argv[1]), 'new': os.path.abspath(sys.argv[2])}
reps = int(sys.argv[3]) if len(sys.argv) > 3 else 2
eps = int(sys.argv[4]) if len(sys.argv) > 4 else 8
os.chdir(os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))
tmp = tempfile.mkdtemp(prefix='ltl-twin-compare-')
res = {}
def j(args):
    p = subprocess.run(args, capture_output=True, text=True)
    return json.loads(p.stdout.strip().splitlines()[-1])
for r in range(reps):
    for name, b in (bins.items() if r % 2 == 0 else reversed(list(bins.items()))):
        for t in ['task1', 'task2']:
            d = j([b, 'run', f'specs/{t}.toml', '--no-record', '--json'])
            res.setdefault((name, t, 'norec_wall'), []).append(d['wall_time_s']); res.setdefault((name,t,'sim'),[]).append(d['sim_time_s'])
            d = j([b, 'run', f'specs/{t}.toml', '--out', os.path.join(tmp, f'{name}.rrd'), '--json'])
            res.setdefault((name, t, 'rec_wall'), []).append(d['wall_time_s'])
            for th in [1, 2]:
                out = os.path.join(tmp, f'batch-{name}')
                shutil.rmtree(out, ignore_errors=True)
                d = j([b, 'batch', f'specs/{t}.toml', '--episodes', str(eps), '--threads', str(th), '--out', out, '--json'])
                res.setdefault((name, t, f'epm{th}'), []).append(d['episodes_per_minute'])
                assert d['successes'] == d['episodes'], d
med = {k: statistics.median(v) for k, v in res.items()}
for t in ['task1', 'task2']:
    sim = med[('new', t, 'sim')]
    print(f"{t}: sim {sim:.1f} s")
    for key in ['norec_wall', 'rec_wall']:
        o, n = med[('old', t, key)], med[('new', t, key)]
        print(f"  {key}: old {o:.2f} s ({med[('old',t,'sim')]/o:.0f}x RT), new {n:.2f} s ({sim/n:.0f}x RT), speed-up {o/n:.2f}x")
    for key in ['epm1', 'epm2']:
        o, n = med[('old', t, key)], med[('new', t, key)]
        print(f"  {key}: old {o:.1f}/min, new {n:.1f}/min, ratio {n/o:.2f}x")
shutil.rmtree(tmp, ignore_errors=True)
