"""parakin calibrate alone at 10^5 and 10^6 samples (BENCHMARKS.md): the data of calibrate_vs_scipy.py at more samples, three runs each, peak RSS by /usr/bin/time. Run from the repository root after cargo build --release."""
import sys, os, time, subprocess, json, tempfile
sys.path.insert(0, 'crates/parakin-cli/benches')
import numpy as np
import calibrate_vs_scipy as c
BIN = c.BIN
for samples in [100_000, 1_000_000]:
    with tempfile.TemporaryDirectory() as w:
        ex = os.path.join(w, 'e.toml'); tr = os.path.join(w, 't.csv'); jo = os.path.join(w, 'j.csv')
        subprocess.run([BIN, 'calibrate', '--robot', 'paper', '--suggest-path', '--output', ex], check=True, capture_output=True)
        subprocess.run([BIN, 'plan', '--robot', 'paper', '--path', ex, '--ts', repr(52.08 / samples), '--output', tr], check=True, capture_output=True)
        subprocess.run([BIN, 'ik', '--robot', 'examples/miscalibrated.toml', '--input', tr, '--output', jo], check=True, capture_output=True)
        m = c.read_csv(jo, ['q1', 'q2', 'q3', 'q4'])
        count = 2 * np.pi / 65536
        m = np.round(m / count) * count
        q = os.path.join(w, 'q.csv')
        np.savetxt(q, np.column_stack([np.arange(len(m)), m]), delimiter=',', header='t,q1,q2,q3,q4', comments='', fmt='%.17g')
        times = []
        for rep in range(3):
            t0 = time.perf_counter()
            out = subprocess.run(['/usr/bin/time', '-f', '%M', BIN, 'calibrate', '--robot', 'paper', '--input', q, '--output', os.path.join(w, 'c.toml'), '--report', os.path.join(w, 'r.json')], check=True, capture_output=True, text=True)
            times.append(time.perf_counter() - t0)
            rss = int(out.stderr.strip().splitlines()[-1])
        r = json.load(open(os.path.join(w, 'r.json')))
        print(f"| {len(m)} | {min(times):.2f} | {sorted(times)[1]:.2f} | {max(times):.2f} | {rss/1024:.0f} | {r['iterations']} | {r['residual_rms_after']:.3e} |", flush=True)
