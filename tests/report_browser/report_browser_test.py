#!/usr/bin/env python3
"""Both HTML reports in a real browser: Debian's chromium driven by chromium-driver
through Selenium (python3-selenium).

  report_browser_test.py analyzer CANANALYZE SOURCE_DIR WORK_DIR
  report_browser_test.py bench HILBENCH SOURCE_DIR WORK_DIR

Each mode writes the report of a passing and of a failing run (cananalyze on the short
AGV trace with fixtures/requirements/agv-short.yaml and agv-short-fail.yaml, and the
two-bus trace on one page; hilbench on
fixtures/campaigns/paper.yaml and report-failing.yaml), opens each page from the file and
checks, failing with the reason:
  - the console holds no error (nothing at level SEVERE); no id is used twice;
  - every plot (figure.plot) has its SVG with a non-empty x and y axis label;
  - clicking a column head of every sortable table with two or more distinct values
    reorders its rows into that column's order, both ways;
  - a click on a row with a detail shows its histogram in the panel under the table;
  - the filter box hides the rows that do not match;
  - a time plot's zoom button draws its dygraphs chart;
  - every in-page link (href="#...") resolves to an element, and a failing run has at
    least one evidence link;
  - the page without script still holds every plot (it reads without script);
  - the DBC signals are plotted over time: on cananalyze's passing page those its
    requirements file names (plot_signals), on the bench's the defaults.
The screenshot (PNG) and the printed page (PDF) of each report are kept in WORK_DIR.
"""
import base64
import os
import shutil
import subprocess
import sys
import tempfile

try:
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
except ImportError:
    sys.exit("report_browser_test: python3-selenium is missing (scripts/setup installs it)")

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
DRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"


def fail(msg):
    print(f"FAIL: {msg}", flush=True)
    sys.exit(1)


def run(cmd, ok_codes):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if p.returncode not in ok_codes:
        fail(f"{' '.join(cmd)} exited {p.returncode}:\n{p.stdout[-3000:]}")
    return p.stdout


def browser(scratch, script=True):
    """A headless chromium whose profile and temporary files (its singleton socket and
    cookie) live in SCRATCH, which the caller removes; without it chromium leaves an
    org.chromium.Chromium.* folder in /tmp behind on every run."""
    for path in (CHROMIUM, DRIVER):
        if not os.path.exists(path):
            fail(f"{path} is missing: install chromium and chromium-driver (scripts/setup does)")
    os.makedirs(scratch, exist_ok=True)
    o = Options()
    o.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
              "--window-size=1300,1800", "--disable-extensions", "--no-first-run",
              "--user-data-dir=" + os.path.join(scratch, "profile")):
        o.add_argument(a)
    o.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    if not script:
        o.add_experimental_option("prefs", {"profile.managed_default_content_settings.javascript": 2})
    d = webdriver.Chrome(service=Service(DRIVER, env=dict(os.environ, TMPDIR=scratch)), options=o)
    if not os.path.isdir(os.path.join(scratch, "profile")):
        d.quit()
        fail(f"chromium did not take its profile in {scratch}")
    return d


def check_page(d, path, name, work, failing, want_plots=()):
    d.get("file://" + os.path.abspath(path))
    errors = [e for e in d.get_log("browser") if e.get("level") == "SEVERE"]
    if errors:
        fail(f"{name}: console errors: {errors}")

    dup = d.execute_script("""
        const seen = new Map();
        document.querySelectorAll('[id]').forEach(e => seen.set(e.id, (seen.get(e.id) || 0) + 1));
        return Array.from(seen).filter(([k, n]) => n > 1).map(([k]) => k);""")
    if dup:
        fail(f"{name}: ids used more than once: {dup[:10]}")

    plots = d.find_elements(By.CSS_SELECTOR, "figure.plot")
    if not plots:
        fail(f"{name}: no plot on the page")
    labels = d.execute_script("""
        return Array.from(document.querySelectorAll('figure.plot')).map(f => {
          const svg = f.querySelector('svg');
          const x = svg && svg.querySelector('.axis-label.x');
          const y = svg && svg.querySelector('.axis-label.y');
          return [f.id, !!svg, x ? x.textContent.trim() : '', y ? y.textContent.trim() : ''];
        });""")
    for pid, has_svg, x, y in labels:
        if not has_svg or not x or not y:
            fail(f"{name}: plot '{pid}' lacks its SVG or an axis label (x '{x}', y '{y}')")
    for prefix in want_plots:
        if not any(pid.startswith(prefix) for pid, _, _, _ in labels):
            fail(f"{name}: no plot '{prefix}...' on the page")

    # Sorting: every sortable table, the first column with two distinct sort keys.
    sorted_tables = 0
    for table in d.find_elements(By.CSS_SELECTOR, "table.sortable"):
        tid = table.get_attribute("id")
        info = d.execute_script("""
            const t = document.getElementById(arguments[0]);
            const rows = Array.from(t.tBodies[0].rows);
            const heads = Array.from(t.tHead.rows[0].cells);
            for (let i = 0; i < heads.length; ++i) {
              const keys = rows.map(r => r.cells[i] && r.cells[i].getAttribute('data-sort')).filter(k => k !== null);
              if (new Set(keys).size >= 2) return [i, heads[i].getAttribute('data-type')];
            }
            return null;""", tid)
        if info is None:
            continue
        col, kind = info
        head = table.find_elements(By.CSS_SELECTOR, "thead th")[col]
        for descending in (False, True):
            d.execute_script("arguments[0].scrollIntoView(); arguments[0].click();", head)
            keys = d.execute_script("""
                const t = document.getElementById(arguments[0]);
                return Array.from(t.tBodies[0].rows).map(r => r.cells[arguments[1]].getAttribute('data-sort'))
                            .filter(k => k !== null);""", tid, col)
            conv = [float(k) for k in keys] if kind == "number" else keys
            want = sorted(conv, reverse=descending)
            if kind != "number":
                # the page sorts text by code unit, ignoring case
                conv_cmp = [k.lower() for k in conv]
                want_cmp = sorted(conv_cmp, reverse=descending)
            else:
                conv_cmp, want_cmp = conv, want
            if conv_cmp != want_cmp:
                fail(f"{name}: table '{tid}' column {col} not in {'descending' if descending else 'ascending'} "
                     f"order after a click: {keys[:12]}")
        sorted_tables += 1
    if sorted_tables == 0:
        fail(f"{name}: no table could be sorted")

    # A row's detail.
    rows = d.find_elements(By.CSS_SELECTOR, "tr[data-detail]")
    if rows:
        row = rows[0]
        table_id = d.execute_script("return arguments[0].closest('table').id;", row)
        d.execute_script("arguments[0].scrollIntoView(); arguments[0].cells[1].click();", row)
        shown = d.execute_script("""
            const p = document.getElementById(arguments[0] + '-detail');
            return p && !p.hidden && p.querySelectorAll('figure.plot svg').length;""", table_id)
        if not shown:
            fail(f"{name}: a click on a row of '{table_id}' showed no histogram")

    # The filter box.
    boxes = d.find_elements(By.CSS_SELECTOR, "input.filter")
    if boxes:
        box = boxes[0]
        tid = box.get_attribute("id")[: -len("-filter")]
        d.execute_script("arguments[0].scrollIntoView();", box)
        box.send_keys("no row holds this text")
        visible = d.execute_script(
            "return Array.from(document.getElementById(arguments[0]).tBodies[0].rows).filter(r => !r.hidden).length;", tid)
        if visible != 0:
            fail(f"{name}: the filter of '{tid}' left {visible} rows that do not match")
        box.clear()
        d.execute_script("arguments[0].dispatchEvent(new Event('input'));", box)

    # The zoomable view of a time plot (dygraphs, embedded).
    buttons = d.find_elements(By.CSS_SELECTOR, "button.zoom")
    if not buttons:
        fail(f"{name}: no time plot offers a zoomable view")
    d.execute_script("arguments[0].scrollIntoView(); arguments[0].click();", buttons[0])
    canvases = d.execute_script(
        "return arguments[0].closest('figure').querySelectorAll('.dygraph canvas').length;", buttons[0])
    if not canvases:
        fail(f"{name}: the zoom button drew no dygraphs chart")

    # In-page links.
    links = d.execute_script("""
        return Array.from(document.querySelectorAll('a[href^="#"]')).map(a => [a.getAttribute('href'), a.className,
            !!document.getElementById(decodeURIComponent(a.getAttribute('href').slice(1)))]);""")
    broken = [h for h, _, ok in links if not ok]
    if broken:
        fail(f"{name}: links to no element: {broken[:10]}")
    evidence = [h for h, cls, _ in links if "evidence" in cls]
    if failing and not evidence:
        fail(f"{name}: a failing run's report has no evidence link")
    if not failing and evidence:
        fail(f"{name}: a passing run's report links evidence of a failure: {evidence[:5]}")

    errors = [e for e in d.get_log("browser") if e.get("level") == "SEVERE"]
    if errors:
        fail(f"{name}: console errors after the clicks: {errors}")

    d.get("file://" + os.path.abspath(path))  # the page as it opens: failing rows first
    shot = os.path.join(work, name + ".png")
    if not d.save_screenshot(shot):
        fail(f"{name}: no screenshot")
    pdf = d.execute_cdp_cmd("Page.printToPDF", {"printBackground": False})
    with open(os.path.join(work, name + ".pdf"), "wb") as f:
        f.write(base64.b64decode(pdf["data"]))
    print(f"ok {name}: {len(plots)} plots, {sorted_tables} tables sorted, {len(links)} links "
          f"({len(evidence)} to evidence); {shot}", flush=True)
    return len(plots)


def check_without_script(d, path, name, plots):
    d.get("file://" + os.path.abspath(path))
    n = d.execute_script("return document.querySelectorAll('figure.plot svg .axis-label').length;")
    # With script off execute_script still runs (it is the driver's), the page's own did not.
    sorted_heads = d.execute_script("return document.querySelectorAll('th.sortable').length;")
    if sorted_heads:
        fail(f"{name}: the page's script ran although script is off")
    if n < 2 * plots:
        fail(f"{name}: without script {n} axis labels, expected {2 * plots}")


def main():
    if len(sys.argv) != 5 or sys.argv[1] not in ("analyzer", "bench"):
        sys.exit(__doc__)
    mode, tool, src, work = sys.argv[1:]
    os.makedirs(work, exist_ok=True)
    reports = []
    if mode == "analyzer":
        trace = os.path.join(src, "fixtures/traces/agv-short.log")
        dbc = os.path.join(src, "fixtures/agv.dbc")
        for name, req, codes, failing in (("analyzer-pass", "agv-short.yaml", (0,), False),
                                          ("analyzer-fail", "agv-short-fail.yaml", (2,), True)):
            out = os.path.join(work, name)
            run([tool, trace, "--dbc", dbc, "-r", os.path.join(src, "fixtures/requirements", req), "-o", out], codes)
            # agv-short.yaml names signals to plot (the log has none of the defaults).
            reports.append((name, os.path.join(out, "report.html"), failing, () if failing else ("plot-signals-",)))
        out = os.path.join(work, "analyzer-two-buses")
        run([tool, os.path.join(src, "fixtures/traces/agv-two-buses.log"), "--dbc", dbc, "-o", out], (0,))
        reports.append(("analyzer-two-buses", os.path.join(out, "report.html"), False, ()))
    else:
        for name, campaign, codes, failing in (("bench-paper", "paper.yaml", (0,), False),
                                               ("bench-failing", "report-failing.yaml", (1, 2), True)):
            out = os.path.join(work, name)
            shutil.rmtree(out, ignore_errors=True)
            run([tool, "run", os.path.join(src, "fixtures/campaigns", campaign), "--out", out, "-j", "2", "--quiet"],
                codes)
            reports.append((name, os.path.join(out, "report.html"), failing, ("s0-signals-",)))
    with tempfile.TemporaryDirectory(prefix="agv-chromium-") as scratch:
        d = browser(os.path.join(scratch, "with-script"))
        counts = {}
        try:
            for name, path, failing, want in reports:
                counts[name] = check_page(d, path, name, work, failing, want)
        finally:
            d.quit()
        d = browser(os.path.join(scratch, "without-script"), script=False)
        try:
            for name, path, _, _ in reports:
                check_without_script(d, path, name, counts[name])
        finally:
            d.quit()
    print("report_browser_test: every check passed")


if __name__ == "__main__":
    main()
