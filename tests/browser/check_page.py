"""Opens a report page in headless Chromium over the DevTools protocol and checks it.

Fails (exit 1, saying why) when the page logs a console error or an uncaught exception, when an
image is missing or did not decode, when it has no figures, when a link to a file or an in-page
anchor leads nowhere (a combined page of several reports rewrites both), or when it requests
anything but file: and data: URLs (the page must be self-contained). Saves a full-page PNG
screenshot.

usage: check_page.py CHROMIUM PAGE.html SCREENSHOT.png [MIN_FIGURES]
"""

import base64
import json
import os
import re
import subprocess
import sys
import tempfile
import time
import urllib.parse
import urllib.request

import websocket  # websocket-client


def main() -> int:
    chromium, page, shot = sys.argv[1], os.path.abspath(sys.argv[2]), sys.argv[3]
    min_figures = int(sys.argv[4]) if len(sys.argv) > 4 else 1
    profile = tempfile.mkdtemp(prefix="mwm-chromium-")
    proc = subprocess.Popen(
        [chromium, "--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run",
         "--remote-debugging-port=0", f"--user-data-dir={profile}",
         "--window-size=1280,900", "about:blank"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        return check(proc, page, shot, min_figures)
    finally:
        proc.kill()
        proc.wait()


def check(proc, page, shot, min_figures) -> int:
    ws_url = None
    deadline = time.time() + 60
    while ws_url is None and time.time() < deadline:
        line = proc.stderr.readline()
        m = re.search(r"DevTools listening on (ws://\S+)", line)
        if m:
            ws_url = m.group(1)
        elif not line and proc.poll() is not None:
            print("check_page: chromium exited before DevTools came up", file=sys.stderr)
            return 1
    if ws_url is None:
        print("check_page: no DevTools endpoint within 60 s", file=sys.stderr)
        return 1
    port = re.search(r":(\d+)/", ws_url).group(1)
    targets = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json"))
    target = next(t for t in targets if t["type"] == "page")
    ws = websocket.create_connection(target["webSocketDebuggerUrl"], timeout=60, suppress_origin=True)
    seq = [0]
    events = []

    def call(method, **params):
        seq[0] += 1
        ws.send(json.dumps({"id": seq[0], "method": method, "params": params}))
        while True:
            msg = json.loads(ws.recv())
            if msg.get("id") == seq[0]:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            events.append(msg)

    for domain in ("Page", "Runtime", "Log", "Network"):
        call(f"{domain}.enable")
    call("Page.navigate", url="file://" + page)
    loaded = False
    end = time.time() + 60
    while not loaded and time.time() < end:
        if any(e.get("method") == "Page.loadEventFired" for e in events):
            loaded = True
            break
        events.append(json.loads(ws.recv()))
    if not loaded:
        print("check_page: the page did not finish loading within 60 s", file=sys.stderr)
        return 1
    images = call("Runtime.evaluate", returnByValue=True, expression="""
        Array.from(document.images).map(i => ({src: i.currentSrc.slice(0, 60), ok: i.complete && i.naturalWidth > 0,
                                              w: i.naturalWidth, h: i.naturalHeight}))""")["result"]["value"]
    figures = call("Runtime.evaluate", returnByValue=True,
                   expression="document.querySelectorAll('section[id^=fig], section[id*=\"-fig\"]').length")["result"]["value"]
    links = call("Runtime.evaluate", returnByValue=True, expression="""
        Array.from(document.querySelectorAll('a[href]')).map(a => ({href: a.href, raw: a.getAttribute('href'),
            target: a.hash ? !!document.getElementById(decodeURIComponent(a.hash.slice(1))) : null}))""")["result"]["value"]
    # A findings table (the findings stage's page): unticking its first row's verdict hides exactly
    # the rows of that verdict, and ticking it again shows every row.
    filtered = call("Runtime.evaluate", returnByValue=True, expression="""(function(){
        var t = document.querySelector('table.findings'); if (!t) return null;
        var rows = Array.from(t.querySelectorAll('tr[data-v]'));
        if (!rows.length) return {rows: 0};
        var v = rows[0].dataset.v;
        var box = document.querySelector('.fv[value="' + v + '"]'); box.checked = false;
        box.dispatchEvent(new Event('change'));
        var hidden = rows.filter(r => r.style.display === 'none').length;
        var confirmed = rows.filter(r => r.dataset.v === v).length;
        box.checked = true; box.dispatchEvent(new Event('change'));
        return {rows: rows.length, hidden: hidden, confirmed: confirmed,
                shown: rows.filter(r => r.style.display !== 'none').length};
    })()""")["result"].get("value")
    height = call("Runtime.evaluate", returnByValue=True,
                  expression="document.documentElement.scrollHeight")["result"]["value"]
    call("Emulation.setDeviceMetricsOverride", width=1280, height=int(height), deviceScaleFactor=1, mobile=False)
    png = call("Page.captureScreenshot", format="png", captureBeyondViewport=True)["data"]
    with open(shot, "wb") as f:
        f.write(base64.b64decode(png))

    problems = []
    for e in events:
        method, p = e.get("method"), e.get("params", {})
        if method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            problems.append("console error: " + " ".join(str(a.get("value", a.get("description"))) for a in p.get("args", [])))
        elif method == "Runtime.exceptionThrown":
            problems.append("uncaught exception: " + p["exceptionDetails"].get("text", "?"))
        elif method == "Log.entryAdded" and p["entry"]["level"] == "error":
            problems.append("console error: " + p["entry"]["text"])
        elif method == "Network.loadingFailed":
            problems.append(f"failed to load a resource: {p.get('errorText')}")
        elif method == "Network.requestWillBeSent":
            url = p["request"]["url"]
            if not url.startswith(("file:", "data:")):
                problems.append(f"the page requests {url} (it must be self-contained)")
    broken = [i for i in images if not i["ok"]]
    if broken:
        problems.append(f"{len(broken)} of {len(images)} images missing or undecodable: {broken[:3]}")
    for link in links:
        if link["raw"].startswith("#"):
            if not link["target"]:
                problems.append(f"anchor {link['raw']} has no element")
        elif link["href"].startswith("file:"):
            path = urllib.parse.unquote(urllib.parse.urlparse(link["href"]).path)
            if not os.path.exists(path):
                problems.append(f"link {link['raw']} leads to no file ({path})")
    if filtered is not None:
        if filtered["rows"] == 0 or filtered["hidden"] != filtered["confirmed"] or filtered["shown"] != filtered["rows"]:
            problems.append(f"the findings filter does not hide exactly the unticked verdict's rows: {filtered}")
    if figures < min_figures:
        problems.append(f"{figures} figure sections, expected at least {min_figures}")
    print(f"check_page: {page}: {figures} figures, {len(links)} links, {len(images)} images "
          f"({', '.join('%dx%d' % (i['w'], i['h']) for i in images)}), page height {height} px; screenshot {shot}")
    for p in problems:
        print(f"check_page: {p}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
