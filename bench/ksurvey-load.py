#!/usr/bin/python3
# SPDX-License-Identifier: MIT
# ksurvey-load.py - load benchmark of ksurvey serve (not a timed test).
#
#   bench/ksurvey-load.py [-p PARTICIPANTS] [-i ITEMS] [-j THREADS]
#
# Makes a study of ITEMS items (thesis questions, one attention repeat),
# invites PARTICIPANTS, starts `ksurvey serve` on 127.0.0.1 (a free port),
# and runs every participant at once as a thread of its own that, for each
# position, GETs the item page and POSTs an answer (a new connection per
# request, like a browser without keep-alive).  Reports answers per
# second, the latency of the POSTs (median, p99, max), and checks with
# Python's sqlite3 and with `ksurvey export` that every acknowledged answer
# is stored exactly once and none is lost.  ksurvey must be on PATH.
import argparse
import http.client
import os
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import threading
import time


def req(port, method, path, body=None):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
    h = {"Content-Type": "application/x-www-form-urlencoded"} if body else {}
    c.request(method, path, body=body, headers=h)
    r = c.getresponse()
    r.read()
    c.close()
    return r.status


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("-p", type=int, default=50, help="participants (default 50)")
    ap.add_argument("-i", type=int, default=30, help="items (default 30)")
    ap.add_argument("-j", type=int, default=4, help="server threads (default 4)")
    a = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="ksurvey-load.")
    try:
        study, db, port_file = (os.path.join(tmp, n) for n in ("study.txt", "study.db", "port"))
        with open(study, "w") as f:
            for i in range(a.i):
                f.write("item v%03d\n" % i)
        subprocess.run(["ksurvey", "init", study, db], check=True)
        out = subprocess.run(["ksurvey", "invite", "-n", str(a.p), db], check=True,
                             capture_output=True, text=True).stdout
        tokens = [l.split("\t")[1] for l in out.splitlines()[1:]]
        srv = subprocess.Popen(["ksurvey", "serve", "-l", "127.0.0.1:0", "-p", port_file,
                                "-j", str(a.j), db], stderr=subprocess.DEVNULL)
        while not os.path.exists(port_file):
            time.sleep(0.05)
        port = int(open(port_file).read())
        npos = a.i + 1
        lat, acked, errors = [], [], []
        lock = threading.Lock()
        start = threading.Barrier(a.p + 1)

        def participant(n, tok):
            start.wait()
            for pos in range(1, npos + 1):
                try:
                    req(port, "GET", "/s/%s/%d" % (tok, pos))
                    body = "sim=%d&slide=%d&nat=%d&degrade=slows&comments=p%d" % (
                        1 + (n + pos) % 10, 1 + (n * 3 + pos) % 10, 1 + pos % 10, pos)
                    t0 = time.perf_counter()
                    st = req(port, "POST", "/s/%s/%d" % (tok, pos), body)
                    dt = time.perf_counter() - t0
                except OSError as e:
                    with lock:
                        errors.append(str(e))
                    continue
                with lock:
                    if st == 303:
                        lat.append(dt)
                        acked.append((tok, pos - 1))
                    else:
                        errors.append(st)
        th = [threading.Thread(target=participant, args=(n, t)) for n, t in enumerate(tokens)]
        for t in th:
            t.start()
        start.wait()
        t0 = time.perf_counter()
        for t in th:
            t.join()
        wall = time.perf_counter() - t0
        srv.terminate()
        srv.wait()
        con = sqlite3.connect(db)
        ids = dict(con.execute("SELECT token, id FROM participant"))
        stored = set(con.execute("SELECT participant, pos FROM submission"))
        dup = con.execute("SELECT COUNT(*) FROM (SELECT participant, pos, question, COUNT(*) c "
                          "FROM answer GROUP BY 1, 2, 3 HAVING c > 1)").fetchone()[0]
        con.close()
        lost = sum((ids[t], p) not in stored for t, p in acked)
        rows = len(subprocess.run(["ksurvey", "export", db], check=True, capture_output=True,
                                  text=True).stdout.splitlines()) - 2
        lat.sort()
        pct = lambda q: lat[min(len(lat) - 1, int(q * len(lat)))] * 1000
        print("participants %d, items %d (+1 repeat), server threads %d" % (a.p, a.i, a.j))
        print("answers acknowledged %d of %d, errors %d, wall %.2f s" %
              (len(acked), a.p * npos, len(errors), wall))
        print("answers/s %.1f" % (len(acked) / wall))
        print("POST latency ms: median %.1f, p99 %.1f, max %.1f" % (pct(0.5), pct(0.99), lat[-1] * 1000))
        print("lost %d, duplicated %d, export rows %d (expected %d)" %
              (lost, dup, rows, a.p * a.i * 7))
        sys.exit(0 if lost == 0 and dup == 0 and not errors else 1)
    finally:
        shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
