#!/usr/bin/python3
# SPDX-License-Identifier: MIT
# ksurvey-client.py - scripted participants for the ksurvey tests and the
# load benchmark.  Speaks plain HTTP/1.1 to 127.0.0.1 only (http.client),
# reads the database with Python's own sqlite3 module (code independent of
# ksurvey's), and prints one "PASS description" or "FAIL description:
# why" line per check, which the shell tests turn into TAP.
#
#   ksurvey-client.py http PORT DB LINKS         routes, 4xx, escaping
#   ksurvey-client.py kill DB LINKS              SIGKILL mid-submission
#   ksurvey-client.py raters PORT LINKS METRICS SEED   known-relation raters
import http.client
import json
import os
import random
import signal
import sqlite3
import subprocess
import sys
import threading
import time
import urllib.parse

HOST = "127.0.0.1"
THESIS = ("sim", "slide", "nat")
OPTIONS = ("slows", "speeds", "size", "chaotic")


def check(cond, desc, why=""):
    print(("PASS " + desc) if cond else ("FAIL %s: %s" % (desc, why)), flush=True)
    return cond


def request(port, method, path, body=None, headers=None, timeout=30):
    c = http.client.HTTPConnection(HOST, port, timeout=timeout)
    h = dict(headers or {})
    if body is not None and "Content-Type" not in h:
        h["Content-Type"] = "application/x-www-form-urlencoded"
    c.request(method, path, body=body, headers=h)
    r = c.getresponse()
    data = r.read()
    c.close()
    return r.status, dict((k.lower(), v) for k, v in r.getheaders()), data


def links(path):
    rows = []
    with open(path) as f:
        next(f)
        for line in f:
            rater, token, url = line.rstrip("\n").split("\t")
            rows.append((rater, token))
    return rows


def order_of(db, token):
    con = sqlite3.connect(db)
    o = con.execute("SELECT item_order FROM participant WHERE token = ?", (token,)).fetchone()[0]
    con.close()
    return [int(x) for x in o.split(",")]


def keys_of(db):
    """Item keys in study order, from the study text stored in meta."""
    con = sqlite3.connect(db)
    text = con.execute("SELECT value FROM meta WHERE key = 'study'").fetchone()[0]
    con.close()
    return [l.split()[1] for l in text.splitlines() if l.startswith("item ")]


def form(sim, slide, nat, ticks=(), comment=None):
    f = [("sim", str(sim)), ("slide", str(slide)), ("nat", str(nat))]
    f += [("degrade", t) for t in ticks]
    if comment is not None:
        f.append(("comments", comment))
    return urllib.parse.urlencode(f)


def dump(db):
    con = sqlite3.connect(db)
    rows = sorted(con.execute("SELECT participant, pos, question, value, text FROM answer"))
    subs = sorted(con.execute("SELECT participant, pos, item FROM submission"))
    con.close()
    return subs, rows


# ---- http: the routes and what bad requests do ----------------------------
def cmd_http(port, db, linkfile):
    port = int(port)
    (r1, t1), (r2, t2), (r3, t3) = links(linkfile)[:3]
    st, h, _ = request(port, "GET", "/s/%s/" % t1)
    check(st == 303 and h.get("location") == "1", "a new participant starts at item 1",
          "%d %s" % (st, h.get("location")))
    st, h, page = request(port, "GET", "/s/%s/1" % t1)
    page = page.decode()
    check(st == 200 and 'name="sim" value="10"' in page and 'value="chaotic"' in page,
          "the item page has the thesis' questions", page[:200])
    check("no-referrer" in h.get("referrer-policy", "") and
          "default-src 'none'" in h.get("content-security-policy", ""),
          "pages forbid scripts and referrers", str(h))
    check('src="m/' in page, "the item page shows the item's video")
    import re
    links_ = re.findall(r'(?:href|src|action)="([^"]*)"', page)
    check(links_ and not [l for l in links_ if l.startswith("/") or ":" in l],
          "every link is relative (a reverse proxy may add a prefix)", str(links_))

    before = dump(db)
    bad = [
        ("score above the scale", "/s/%s/1" % t1, form(11, 5, 5), 400),
        ("score below the scale", "/s/%s/1" % t1, form(0, 5, 5), 400),
        ("score not a number", "/s/%s/1" % t1, "sim=5x&slide=5&nat=5", 400),
        ("a fraction", "/s/%s/1" % t1, "sim=5.5&slide=5&nat=5", 400),
        ("a missing score", "/s/%s/1" % t1, "sim=5&slide=5", 400),
        ("a score given twice", "/s/%s/1" % t1, "sim=5&sim=6&slide=5&nat=5", 400),
        ("an unknown question", "/s/%s/1" % t1, form(5, 5, 5) + "&evil=1", 400),
        ("an unknown option", "/s/%s/1" % t1, form(5, 5, 5) + "&degrade=melts", 400),
        ("a bad escape", "/s/%s/1" % t1, "sim=%zz&slide=5&nat=5", 400),
        ("a field without =", "/s/%s/1" % t1, "sim&slide=5&nat=5", 400),
        ("a NUL byte in a comment", "/s/%s/1" % t1, form(5, 5, 5) + "&comments=a%00b", 400),
        ("invalid UTF-8", "/s/%s/1" % t1, form(5, 5, 5) + "&comments=%C3%28", 400),
        ("a comment over 4000 bytes", "/s/%s/1" % t1, form(5, 5, 5, comment="x" * 4001), 400),
        ("an unknown token", "/s/%s/1" % ("0" * 32), form(5, 5, 5), 404),
        ("a token of the wrong shape", "/s/%s/1" % t1[:31], form(5, 5, 5), 404),
        ("an item past the end", "/s/%s/99" % t1, form(5, 5, 5), 404),
        ("item 0", "/s/%s/0" % t1, form(5, 5, 5), 404),
        ("a form over 16 KiB", "/s/%s/1" % t1, form(5, 5, 5) + "&x=" + "y" * 17000, 413),
    ]
    for desc, path, body, want in bad:
        st, _, _ = request(port, "POST", path, body)
        check(st == want, "%s gets %d" % (desc, want), "got %d" % st)
    st, _, _ = request(port, "POST", "/s/%s/1" % t1, form(5, 5, 5),
                       {"Content-Type": "text/plain"})
    check(st == 415, "a body that is not a form gets 415", "got %d" % st)
    st, _, _ = request(port, "PUT", "/s/%s/1" % t1, form(5, 5, 5))
    check(st == 405, "PUT gets 405", "got %d" % st)
    # A malformed request line: the server answers 400 and lives on.
    import socket
    s = socket.create_connection((HOST, port), timeout=10)
    s.sendall(b"GARBAGE\r\n\r\n")
    resp = s.recv(100)
    s.close()
    st, _, _ = request(port, "GET", "/style.css")
    check((resp == b"" or resp.startswith(b"HTTP/1.1 4")) and st == 200,
          "a malformed request is refused and the server lives on", repr(resp[:40]))
    check(dump(db) == before, "no bad request changed the database")

    # Comments are stored verbatim and shown as text.
    evil = '<script>alert("x")</script> & <b>bold</b> \'q\'\ttab'
    st, h, _ = request(port, "POST", "/s/%s/1" % t1, form(7, 3, 6, ("slows", "chaotic"), evil))
    check(st == 303 and h.get("location") == "2", "a good answer gets 303 to item 2",
          "%d %s" % (st, h.get("location")))
    con = sqlite3.connect(db)
    stored = con.execute("SELECT text FROM answer WHERE question = 'comments'").fetchone()[0]
    con.close()
    check(stored == evil, "the comment is stored verbatim", repr(stored))
    st, _, page = request(port, "GET", "/s/%s/1" % t1)
    page = page.decode()
    want = ("&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt; &amp; &lt;b&gt;bold&lt;/b&gt;"
            " &#39;q&#39;\ttab</textarea>")
    check(want in page and "<script" not in page and "<b>" not in page,
          "the comment is shown escaped", page[page.find("<textarea"):][:300])
    check('value="7" checked disabled' in page and 'value="chaotic" checked' in page,
          "the answered page shows the answer")
    # Resubmission: the same answer is acknowledged, a different one is not.
    st, h, _ = request(port, "POST", "/s/%s/1" % t1, form(7, 3, 6, ("slows", "chaotic"), evil))
    check(st == 303, "the same answer again gets 303", "got %d" % st)
    after = dump(db)
    st, _, _ = request(port, "POST", "/s/%s/1" % t1, form(8, 3, 6))
    check(st == 409, "a different answer to an answered item gets 409", "got %d" % st)
    check(dump(db) == after and len(after[0]) == 1, "resubmissions stored nothing",
          str(after[0]))
    # Resume: the participant's link leads to the first unanswered item.
    st, h, _ = request(port, "GET", "/s/%s/" % t1)
    check(st == 303 and h.get("location") == "2", "resuming leads to item 2",
          "%d %s" % (st, h.get("location")))
    st, h, _ = request(port, "GET", "/s/%s" % t1)
    check(st == 303 and h.get("location") == t1 + "/", "the link without its slash redirects")

    # Only the study's files are served.
    o = order_of(db, t1)
    st, h, video = request(port, "GET", "/s/%s/m/%d" % (t1, o[0] + 1))
    check(st == 200 and h.get("content-type") == "video/webm" and len(video) > 0,
          "the item's video is served", "%d %s" % (st, h.get("content-type")))
    st, h, part = request(port, "GET", "/s/%s/m/%d" % (t1, o[0] + 1), headers={"Range": "bytes=2-9"})
    check(st == 206 and part == video[2:10] and
          h.get("content-range") == "bytes 2-9/%d" % len(video), "a byte range is served",
          "%d %s" % (st, h.get("content-range")))
    st, _, _ = request(port, "GET", "/s/%s/m/%d" % (t1, o[0] + 1),
                       headers={"Range": "bytes=%d-" % (len(video) + 5)})
    check(st == 416, "a range past the end gets 416", "got %d" % st)
    probes = ["/s/%s/m/../../../../etc/passwd" % t1, "/s/%s/m/..%%2f..%%2fetc%%2fpasswd" % t1,
              "/s/%s/m/%%2e%%2e/%%2e%%2e/etc/passwd" % t1, "/s/%s/../../etc/passwd" % t1,
              "/etc/passwd", "/style.css/../../etc/passwd", "/s/%s/m/0" % t1,
              "/s/%s/m/1x" % t1, "/s/%s/m/99" % t1, "/s/%s/m/01" % t1,
              "/%s" % os.path.basename(db), "/export", "/s/%s/export" % t1,
              "/s/%s/m/%s" % (t1, urllib.parse.quote(os.path.abspath(db), safe=""))]
    for p in probes:
        st, _, data = request(port, "GET", p)
        check(st == 404 and b"root:" not in data and b"SQLite" not in data,
              "%s gets 404" % p, "got %d" % st)
    st, h, css = request(port, "GET", "/style.css")
    check(st == 200 and h.get("content-type", "").startswith("text/css"), "the stylesheet is served")
    behind_proxy(port, t3)


def behind_proxy(port, token):
    """A reverse proxy on 127.0.0.1 that mounts the server under /survey/
    (prefix stripped, Location passed on as it is): a participant follows
    the redirects, the stylesheet and the video, and answers, through it."""
    import http.server
    import re

    class Proxy(http.server.BaseHTTPRequestHandler):
        def log_message(self, *a):
            pass

        def forward(self):
            if not self.path.startswith("/survey/"):
                self.send_error(404)
                return
            n = int(self.headers.get("Content-Length") or 0)
            body = self.rfile.read(n) if n else None
            hdr = {k: v for k, v in self.headers.items() if k.lower() in ("content-type", "range")}
            st, h, data = request(port, self.command, self.path[len("/survey"):], body, hdr)
            self.send_response(st)
            for k in ("content-type", "location", "content-range"):
                if k in h:
                    self.send_header(k, h[k])
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)
        do_GET = do_POST = forward

    srv = http.server.ThreadingHTTPServer((HOST, 0), Proxy)
    th = threading.Thread(target=srv.serve_forever)
    th.start()
    try:
        pport = srv.server_address[1]
        url = "/survey/s/%s/" % token
        st, h, _ = request(pport, "GET", url)
        url = urllib.parse.urljoin(url, h.get("location", ""))
        st, h, page = request(pport, "GET", url)
        page = page.decode()
        refs = re.findall(r'(?:href|src)="([^"]*)"', page)
        got = [request(pport, "GET", urllib.parse.urljoin(url, r))[0] for r in refs]
        action = re.search(r'action="([^"]*)"', page).group(1)
        st2, h2, _ = request(pport, "POST", urllib.parse.urljoin(url, action), form(4, 4, 4))
        check(url == "/survey/s/%s/1" % token and st == 200 and len(refs) == 2 and
              got == [200, 200] and st2 == 303 and
              urllib.parse.urljoin(url, h2.get("location", "")) == "/survey/s/%s/2" % token,
              "behind a reverse proxy under /survey/ every link and redirect works",
              "%s %d %s %s %d" % (url, st, refs, got, st2))
    finally:
        srv.shutdown()
        th.join()


# ---- kill: SIGKILL in the middle of many submissions -----------------------
def start_server(db, portfile):
    if os.path.exists(portfile):
        os.unlink(portfile)
    p = subprocess.Popen(["ksurvey", "serve", "-l", "127.0.0.1:0", "-p", portfile, "-j", "4", db],
                         stderr=subprocess.DEVNULL)
    for _ in range(300):
        if os.path.exists(portfile):
            with open(portfile) as f:
                return p, int(f.read())
        if p.poll() is not None:
            break
        time.sleep(0.05)
    p.kill()
    raise SystemExit("ksurvey serve did not start")


def answers_for(rater_index, npos):
    """The answer of one rater to every position, a function of both."""
    return [form(1 + (rater_index * 7 + pos * 3) % 10, 1 + (rater_index + pos) % 10,
                 1 + (rater_index * 3 + pos) % 10,
                 [OPTIONS[(rater_index + pos) % 4]] if (rater_index + pos) % 3 == 0 else [],
                 "r%d p%d" % (rater_index, pos)) for pos in range(npos)]


def cmd_kill(db, linkfile):
    people = links(linkfile)
    npos = len(order_of(db, people[0][1]))
    plan = {(t, pos): answers_for(i, npos)[pos] for i, (_, t) in enumerate(people)
            for pos in range(npos)}
    acked, sent = set(), set()
    lock = threading.Lock()
    proc, port = start_server(db, "port")
    stop = threading.Event()

    def participant(token):
        for pos in range(npos):
            if stop.is_set():
                return
            with lock:
                sent.add((token, pos))
            try:
                st, h, _ = request(port, "POST", "/s/%s/%d" % (token, pos + 1),
                                   plan[(token, pos)], timeout=10)
            except (OSError, http.client.HTTPException):
                return
            if st == 303:
                with lock:
                    acked.add((token, pos))
            else:
                return
    threads = [threading.Thread(target=participant, args=(t,)) for _, t in people]
    for t in threads:
        t.start()
    total = len(plan)
    # Kill once about a third is acknowledged, with requests in flight.
    deadline = time.time() + 60
    while time.time() < deadline:
        with lock:
            if len(acked) >= total // 3:
                break
        time.sleep(0.002)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    stop.set()
    for t in threads:
        t.join()
    check(proc.returncode == -signal.SIGKILL, "the server was killed with SIGKILL")
    with lock:
        inflight = len(sent) - len(acked)
    check(0 < len(acked) < total, "it was killed in the middle (%d of %d acknowledged, %d unanswered"
          " requests)" % (len(acked), total, inflight), "acked %d" % len(acked))

    def verify(expect_all):
        subs, rows = dump(db)
        token_id = dict(sqlite3.connect(db).execute("SELECT token, id FROM participant"))
        have = {(p, pos) for p, pos, _ in subs}
        lost = [k for k in acked if (token_id[k[0]], k[1]) not in have]
        check(not lost, "every acknowledged answer is in the database%s" %
              (" after the restart" if expect_all else ""), "lost %s" % lost[:5])
        keyset = [(p, pos, q) for p, pos, q, _, _ in rows]
        check(len(keyset) == len(set(keyset)) and len(subs) == len(set(have)),
              "no answer is stored twice")
        # Every stored answer is exactly the one sent (the rows rebuilt).
        inv = {v: k for k, v in token_id.items()}
        byq = {}
        for p, pos, q, v, t in rows:
            byq.setdefault((inv[p], pos), {})[q] = t if t is not None else v
        wrong = []
        for k, got in byq.items():
            f = urllib.parse.parse_qs(plan[k])
            want = {"sim": int(f["sim"][0]), "slide": int(f["slide"][0]), "nat": int(f["nat"][0]),
                    "comments": f["comments"][0]}
            for o in OPTIONS:
                want["degrade." + o] = int(o in f.get("degrade", []))
            if got != want:
                wrong.append(k)
        check(not wrong, "every stored answer is the one sent", str(wrong[:3]))
        if expect_all:
            check(len(have) == total, "after resubmitting, every answer is there once",
                  "%d of %d" % (len(have), total))
    verify(False)
    # The participants come back and resend everything, the acknowledged
    # answers too: the same answers are acknowledged again, nothing doubles.
    proc, port = start_server(db, "port")
    bad = []
    for (token, pos), body in plan.items():
        st, _, _ = request(port, "POST", "/s/%s/%d" % (token, pos + 1), body)
        if st != 303:
            bad.append((token, pos, st))
    check(not bad, "every resubmission is acknowledged", str(bad[:3]))
    proc.send_signal(signal.SIGTERM)
    rc = proc.wait()
    check(rc == 0, "the restarted server stops cleanly on SIGTERM", "exit %d" % rc)
    verify(True)


# ---- raters: scores a known function of a metric plus noise ----------------
def cmd_raters(port, linkfile, metrics, seed):
    port = int(port)
    x = {}
    with open(metrics) as f:
        next(f)
        for line in f:
            k, v = line.split("\t")
            x[k] = float(v)
    people = links(linkfile)
    db = os.environ["KSURVEY_DB"]
    keys = keys_of(db)
    a, b, sd = 9.0, -0.06, 1.2
    for who, (_, token) in enumerate(people):
        for pos, item in enumerate(order_of(db, token)):
            m = x[keys[item]]
            # One generator per rater and item: the scores do not depend
            # on the order ksurvey invite drew (from getrandom), so the
            # test's statistics are the same on every run.
            rng = random.Random("%s %d %d" % (seed, who, item))

            def score():
                return max(1, min(10, round(a + b * m + rng.gauss(0, sd))))
            body = form(score(), score(), score())
            st, _, _ = request(port, "POST", "/s/%s/%d" % (token, pos + 1), body)
            if st != 303:
                check(False, "a scripted rater's answer is acknowledged", "got %d" % st)
                return
    check(True, "%d scripted raters answered %d items" % (len(people), len(keys)))
    json.dump({"a": a, "b": b, "sd": sd}, open("truth.json", "w"))


if __name__ == "__main__":
    cmd = sys.argv[1]
    {"http": cmd_http, "kill": cmd_kill, "raters": cmd_raters}[cmd](*sys.argv[2:])
