/* The check-in page's script (templates/page.html.j2; analysis/publish/page.py writes the data).
 *
 * Draws every overlay and every claim's distributions with uPlot (inlined before this script)
 * from the JSON in #checkin-data. Names from logs and templates reach the DOM only as text
 * (textContent), never as markup. When every plot has drawn (one animation frame after the
 * script), window.checkinPage says so ({ready, readyAt: ms since navigation start, scriptMs,
 * renderMs: since this script started, timings: per plot}) and <html data-ready="1"> is set
 * (the browser tests and bench/bench_page.py wait for it).
 */
(function () {
  "use strict";
  const started = performance.now();
  const page = (window.checkinPage = { ready: false, plots: [], dists: [], renderMs: null, errors: [] });

  function fail(err) {
    page.errors.push(String(err && err.stack || err));
    const box = document.getElementById("page-error");
    if (box) {
      box.hidden = false;
      box.textContent = "This page failed to draw a plot: " + (err && err.message || err);
    }
    throw err;
  }

  // --- data ---------------------------------------------------------------------------
  function bytes(b64) {
    const bin = atob(b64);
    const out = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out.buffer;
  }
  // float32 base64 -> an array uPlot draws (null: a gap; on a log axis also every value <= 0)
  function floats(b64, log) {
    const a = new Float32Array(bytes(b64));
    const out = new Array(a.length);
    for (let i = 0; i < a.length; i++) {
      const v = a[i];
      out[i] = Number.isFinite(v) && (!log || v > 0) ? v : null;
    }
    return out;
  }
  function ints(b64) { return Array.from(new Int16Array(bytes(b64))); }
  function fmt(v) {
    if (v == null || !Number.isFinite(v)) return "n/a";
    const a = Math.abs(v);
    return a !== 0 && (a < 1e-3 || a >= 1e5) ? v.toExponential(3) : String(Number(v.toPrecision(4)));
  }
  function el(tag, cls, text) {
    const e = document.createElement(tag);
    if (cls) e.className = cls;
    if (text != null) e.textContent = text;
    return e;
  }
  function alpha(hex, a) {
    const n = parseInt(hex.slice(1), 16);
    return "rgba(" + (n >> 16 & 255) + "," + (n >> 8 & 255) + "," + (n & 255) + "," + a + ")";
  }
  // tick labels: every tick of a linear axis with the decimals its step needs; a log axis its
  // decades (all its ticks when it spans under two decades)
  function ticks(log) {
    return function (u, splits, axisIdx, space, incr) {
      const live = splits.filter(function (v) { return v != null && Number.isFinite(v); });
      if (log) {
        const span = live.length ? Math.max.apply(null, live) / Math.min.apply(null, live) : 1;
        return splits.map(function (v) {
          if (v == null || !(v > 0)) return "";
          const e = Math.log10(v);
          if (Math.abs(e - Math.round(e)) < 1e-6) {
            const k = Math.round(e);
            return k >= -3 && k <= 4 ? String(Number(Math.pow(10, k).toPrecision(1))) : "1e" + k;
          }
          return span < 100 ? String(Number(v.toPrecision(2))) : "";
        });
      }
      const dec = incr > 0 ? Math.max(0, Math.min(12, -Math.floor(Math.log10(incr) + 1e-9))) : 0;
      const big = live.some(function (v) { return v !== 0 && (Math.abs(v) < 1e-3 || Math.abs(v) >= 1e5); });
      return splits.map(function (v) {
        if (v == null) return "";
        if (v === 0) return "0";
        return big ? v.toExponential(Math.max(0, Math.min(6, Math.round(Math.log10(Math.abs(v) / incr))))) : v.toFixed(dec);
      });
    };
  }
  // a log axis's grid: a line at each decade only, the minor ticks (2 .. 9 x 10^k) kept as
  // ticks; every split when the view spans under two decades (where every tick is labelled,
  // as ticks(true) does). uPlot's default draws a grid line at every minor split, which on a
  // range of several decades reads as grey bands (matplotlib, the PDF: a grid on the majors only)
  function decade(v) { return v != null && v > 0 && Math.abs(Math.log10(v) - Math.round(Math.log10(v))) < 1e-6; }
  function logGrid(u, splits) {
    const live = splits.filter(function (v) { return v != null && v > 0; });
    const span = live.length ? Math.max.apply(null, live) / Math.min.apply(null, live) : 1;
    return span < 100 ? splits : splits.map(function (v) { return decade(v) ? v : null; });
  }
  // an axis of a plot: its label, tick labels and (on a log scale) the decades' grid
  function axis(label, log, extra) {
    const a = { label: label, labelSize: 22, values: ticks(log) };
    if (log) a.grid = { filter: logGrid };
    return Object.assign(a, extra || {});
  }
  // every overlay frame is as wide as the main column: measured once (reading a width per plot
  // after inserting the one before forces a layout of the whole page each time)
  let frameWidth = null;
  function width(frame, fresh) {
    if (frameWidth === null || fresh) frameWidth = frame.clientWidth || 1000;
    return Math.max(320, Math.min(frameWidth, 1200));
  }

  // --- shared plot pieces -------------------------------------------------------------
  const SHADE = "rgba(150,150,150,0.18)";
  // a variant flown in another regime than the incumbent's (matplotlib's "--" at the page's widths)
  const VARIANT_DASH = [7, 4];
  function shadeSpans(spans) {
    return function (u) {
      const ctx = u.ctx, top = u.bbox.top, h = u.bbox.height;
      ctx.save();
      ctx.fillStyle = SHADE;
      for (const [a, b] of spans) {
        const x0 = u.valToPos(a, "x", true), x1 = u.valToPos(b, "x", true);
        const l = Math.max(x0, u.bbox.left), r = Math.min(x1, u.bbox.left + u.bbox.width);
        if (r > l) ctx.fillRect(l, top, r - l, h);
      }
      ctx.restore();
    };
  }
  // horizontal (or vertical) reference lines, each in the style the PDF draws it in (the page data
  // carries it: analysis.plots.reference); drawn before the series, so a variant lying on a floor
  // keeps its colour and dashes
  function drawRefs(lines, axis) {
    return function (u) {
      const ctx = u.ctx;
      ctx.save();
      ctx.beginPath();
      ctx.rect(u.bbox.left, u.bbox.top, u.bbox.width, u.bbox.height);
      ctx.clip();
      for (const ln of lines) {
        if (!ln.show) continue;
        const v = axis === "y" ? ln.y : ln.x;
        if (v == null || (u.scales[axis].distr === 3 && v <= 0)) continue;
        const p = u.valToPos(v, axis, true);
        ctx.strokeStyle = ln.colour;
        ctx.lineWidth = ln.width * devicePixelRatio;
        ctx.lineCap = "round";
        ctx.setLineDash(ln.dash.map((d) => d * devicePixelRatio));
        ctx.beginPath();
        if (axis === "y") { ctx.moveTo(u.bbox.left, p); ctx.lineTo(u.bbox.left + u.bbox.width, p); }
        else { ctx.moveTo(p, u.bbox.top); ctx.lineTo(p, u.bbox.top + u.bbox.height); }
        ctx.stroke();
      }
      ctx.restore();
    };
  }
  function refStyle(line) {
    return { y: line.y, x: line.x, label: line.label, show: true, kind: line.kind,
             colour: line.colour || "#303030", dash: line.dash || [], width: line.width || 1 };
  }

  // wheel zoom on x around the cursor, Shift+drag (or the middle button) to pan x
  function wheelPan(getFull) {
    return {
      hooks: {
        ready: function (u) {
          const over = u.over;
          over.addEventListener("wheel", function (e) {
            e.preventDefault();
            const min = u.scales.x.min, max = u.scales.x.max, full = getFull();
            const at = u.posToVal(e.offsetX, "x");
            const f = e.deltaY < 0 ? 0.8 : 1.25;
            let a = at - (at - min) * f, b = at + (max - at) * f;
            if (b - a >= full[1] - full[0]) { a = full[0]; b = full[1]; }
            u.setScale("x", { min: a, max: b });
          }, { passive: false });
          u.root.addEventListener("mousedown", function (e) {
            if (!(e.shiftKey || e.button === 1) || !over.contains(e.target)) return;
            e.stopPropagation();
            e.preventDefault();
            const x0 = e.clientX, min = u.scales.x.min, max = u.scales.x.max;
            const perPx = (max - min) / u.bbox.width * devicePixelRatio;
            function move(ev) { const d = (ev.clientX - x0) * perPx; u.setScale("x", { min: min - d, max: max - d }); }
            function up() { document.removeEventListener("mousemove", move); document.removeEventListener("mouseup", up); }
            document.addEventListener("mousemove", move);
            document.addEventListener("mouseup", up);
          }, true);
        },
      },
    };
  }

  // a legend entry; its swatch a box (a window) or the line as drawn: colour, width, dashes
  const SVG = "http://www.w3.org/2000/svg";
  function lineSwatch(line) {
    const svg = document.createElementNS(SVG, "svg");
    svg.setAttribute("class", "swatch line");
    svg.setAttribute("width", "28");
    svg.setAttribute("height", "10");
    const ln = document.createElementNS(SVG, "line");
    ln.setAttribute("x1", "1"); ln.setAttribute("x2", "27"); ln.setAttribute("y1", "5"); ln.setAttribute("y2", "5");
    ln.setAttribute("stroke", line.colour);
    ln.setAttribute("stroke-width", String(Math.max(1.2, line.width)));
    if (line.dash && line.dash.length) ln.setAttribute("stroke-dasharray", line.dash.join(" "));
    if (line.round) ln.setAttribute("stroke-linecap", "round");
    svg.appendChild(ln);
    return svg;
  }
  function legendItem(ul, label, swatch, onClick, fullTitle) {
    const li = el("li", onClick ? "" : "ref");
    if (swatch.box) {
      const sw = el("span", "swatch box");
      sw.style.background = swatch.box;
      li.appendChild(sw);
    } else {
      li.appendChild(lineSwatch(swatch));
    }
    const name = el("span", "name", label);
    name.title = fullTitle || label;
    li.appendChild(name);
    if (onClick) li.addEventListener("click", onClick);
    ul.appendChild(li);
    return li;
  }

  // --- an overlay ---------------------------------------------------------------------
  function overlay(fig) {
    const frame = document.querySelector('figure.plot-frame[data-figure="' + fig.index + '"]');
    const target = frame.querySelector(".plot"), legend = frame.querySelector(".legend");
    const log = fig.yscale === "log";
    const n = fig.cells, step = n ? (fig.t1 - fig.t0) / n : 0;
    const xs = new Array(n);
    for (let i = 0; i < n; i++) xs[i] = fig.t0 + (i + 0.5) * step;
    const data = [xs], series = [{}], bands = [], groups = {};
    const meta = [];
    fig.bands.forEach(function (b, k) {
      const mid = floats(b.mid, log), lo = floats(b.lo, log), hi = floats(b.hi, log);
      const base = data.length;
      data.push(mid, lo, hi);
      const dash = b.dash ? VARIANT_DASH : undefined;
      series.push({ label: "band " + k, stroke: b.colour, width: b.width, dash: dash, points: { show: false }, spanGaps: false },
                  { label: "low " + k, stroke: "rgba(0,0,0,0)", width: 0, points: { show: false } },
                  { label: "high " + k, stroke: "rgba(0,0,0,0)", width: 0, points: { show: false } });
      bands.push({ series: [base + 2, base + 1], fill: alpha(b.colour, b.incumbent ? 0.16 : 0.24) });
      meta.push({ band: b, mid: mid, lo: lo, hi: hi, loRun: ints(b.lo_run), hiRun: ints(b.hi_run), idx: base });
      (groups[b.variant] = groups[b.variant] || []).push(meta.length - 1);
    });
    const refs = fig.lines.map(refStyle);
    const full = [n ? xs[0] : 0, n ? xs[n - 1] : 1];
    const tip = el("div", "tooltip");
    tip.hidden = true;
    const opts = {
      width: width(frame), height: 340, legend: { show: false },
      cursor: { drag: { x: true, y: false, setScale: true }, points: { show: false } },
      scales: { x: { time: false }, y: log ? { distr: 3 } : {} },
      axes: [axis(fig.xlabel, false), axis(fig.ylabel, log, { size: 64 })],
      series: series, bands: bands,
      plugins: [wheelPan(function () { return full; })],
      hooks: {
        drawClear: [shadeSpans(fig.spans), drawRefs(refs, "y")],
        setCursor: [function (u) { hover(u); }],
      },
    };
    const u = new uPlot(opts, data, target);
    target.appendChild(tip);
    u.over.addEventListener("mouseleave", function () { tip.hidden = true; });

    function hover(u) {
      const i = u.cursor.idx, top = u.cursor.top;
      if (i == null || top == null || top < 0) { tip.hidden = true; return; }
      // the line nearest the cursor; past a few pixels from every line, the narrowest band it is in
      let best = null, bestD = Infinity, band = null, bandW = Infinity;
      for (const m of meta) {
        if (!u.series[m.idx].show) continue;
        const v = m.mid[i];
        if (v == null) continue;
        const py = u.valToPos(v, "y");
        const d = Math.abs(top - py);
        if (d < bestD) { bestD = d; best = m; }
        if (m.lo[i] != null && m.hi[i] != null) {
          const ly = u.valToPos(m.lo[i], "y"), hy = u.valToPos(m.hi[i], "y");
          if (top >= Math.min(ly, hy) && top <= Math.max(ly, hy) && Math.abs(ly - hy) < bandW) { bandW = Math.abs(ly - hy); band = m; }
        }
      }
      if (bestD > 8 && band !== null) { best = band; bestD = 0; }
      if (best === null || bestD > 40) { tip.hidden = true; return; }
      const b = best.band;
      tip.textContent = "";
      tip.appendChild(el("span", "tip-name", b.variant));
      const several = b.runs.length > 1;
      tip.appendChild(el("span", "tip-line", several ? b.runs.length + " runs (seeds " + b.seeds.join(", ") + "): median"
                                                     : "run " + b.runs[0] + " (seed " + b.seeds[0] + ")"));
      tip.appendChild(el("span", "tip-line", "t = " + fmt(xs[i]) + " s, value " + fmt(best.mid[i])));
      if (best.lo[i] != null && best.hi[i] != null && (several || best.lo[i] !== best.hi[i])) {
        const who = function (r) { return r >= 0 ? " (seed " + b.seeds[r] + ", run " + b.runs[r] + ")" : ""; };
        tip.appendChild(el("span", "tip-line", "lowest " + fmt(best.lo[i]) + (several ? who(best.loRun[i]) : "")));
        tip.appendChild(el("span", "tip-line", "highest " + fmt(best.hi[i]) + (several ? who(best.hiRun[i]) : "")));
      }
      tip.hidden = false;
      const left = u.cursor.left + u.bbox.left / devicePixelRatio;
      tip.style.left = Math.min(left + 14, u.over.clientWidth - 200) + "px";
      tip.style.top = Math.max(0, top + u.bbox.top / devicePixelRatio - 10) + "px";
    }

    // the legend: one entry per variant (all its bands), then the window and the reference lines
    const items = {};
    Object.keys(groups).forEach(function (variant) {
      const first = meta[groups[variant][0]].band;
      const label = variant + (first.incumbent && variant !== "incumbent" ? " (incumbent)" : "") +
        (first.runs.length > 1 || groups[variant].length > 1 ? " (" + groups[variant].reduce(function (s, k) { return s + meta[k].band.runs.length; }, 0) + " runs)" : "");
      items[variant] = legendItem(legend, label, { colour: first.colour, width: first.width, dash: first.dash ? VARIANT_DASH : [] }, function (e) {
        const only = e.altKey;
        Object.keys(groups).forEach(function (v) {
          const show = only ? v === variant : (v === variant ? !u.series[meta[groups[v][0]].idx].show : u.series[meta[groups[v][0]].idx].show);
          setVariant(v, show);
        });
      }, variant + (first.regime ? " (" + first.regime + ")" : ""));
      items[variant].dataset.variant = variant;
    });
    function setVariant(v, show) {
      u.batch(function () {
        for (const k of groups[v]) for (let j = 0; j < 3; j++) u.setSeries(meta[k].idx + j, { show: show });
      });
      items[v].classList.toggle("off", !show);
    }
    if (fig.spans.length && fig.window) legendItem(legend, fig.window + " window", { box: "#999999" }, null);
    refs.forEach(function (r) { legendItem(legend, r.label, { colour: r.colour, width: r.width, dash: r.dash, round: true }, null); });

    const reset = frame.querySelector("button.reset");
    if (reset) reset.addEventListener("click", function () { u.setScale("x", { min: full[0], max: full[1] }); });
    const toWindow = frame.querySelector("button.to-window");
    if (toWindow && fig.spans.length) toWindow.addEventListener("click", function () {
      u.setScale("x", { min: fig.spans[0][0], max: fig.spans[fig.spans.length - 1][1] });
    });
    page.plots.push({ name: fig.name, u: u, variants: Object.keys(groups), groups: groups, meta: meta, legend: items,
                      setVariant: setVariant });
  }

  // --- a claim's distribution panel ----------------------------------------------------
  let panelWidth = null;
  function distWidth(target) {
    if (panelWidth === null) panelWidth = target.clientWidth || 560;
    return Math.max(320, Math.min(panelWidth, 640));
  }
  function distribution(claimIndex, panelIndex, p) {
    const frame = document.querySelector('.claim-dists[data-claim="' + claimIndex + '"] .dist-frame[data-panel="' + panelIndex + '"]');
    const target = frame.querySelector(".plot"), legend = frame.querySelector(".legend");
    const log = p.xscale === "log";
    const sets = p.curves.map(function (c) {
      const keep = c.x.map(function (x) { return x != null && (!log || x > 0); });
      return [c.x.filter(function (_, i) { return keep[i]; }), c.f.filter(function (_, i) { return keep[i]; }),
              c.lo.filter(function (_, i) { return keep[i]; }), c.hi.filter(function (_, i) { return keep[i]; })];
    });
    const tables = [];
    sets.forEach(function (s) { tables.push([s[0], s[1]], [s[0], s[2]], [s[0], s[3]]); });
    const data = tables.length ? uPlot.join(tables) : [[]];
    const series = [{}], bands = [];
    p.curves.forEach(function (c, k) {
      series.push({ label: c.label, stroke: c.colour, width: c.width, dash: c.dash ? VARIANT_DASH : undefined, spanGaps: true, points: { show: false } },
                  { label: "lo", stroke: "rgba(0,0,0,0)", width: 0, spanGaps: true, points: { show: false } },
                  { label: "hi", stroke: "rgba(0,0,0,0)", width: 0, spanGaps: true, points: { show: false } });
      if (c.runs > 1) bands.push({ series: [3 * k + 3, 3 * k + 2], fill: alpha(c.colour, 0.2) });
    });
    const vlines = [], hlines = [], points = [];
    p.marks.forEach(function (m) {
      if (m.kind === "vline") vlines.push(refStyle(m)); else if (m.kind === "hline") hlines.push(refStyle(m)); else points.push(m);
    });
    const drawPoints = function (u) {
      const ctx = u.ctx;
      ctx.save();
      for (const m of points) {
        if (m.x == null || m.y == null || (log && m.x <= 0)) continue;
        const x = u.valToPos(m.x, "x", true), y = u.valToPos(m.y, "y", true);
        ctx.beginPath();
        ctx.arc(x, y, 4.5 * devicePixelRatio, 0, 2 * Math.PI);
        ctx.fillStyle = "#ffffff";
        ctx.fill();
        ctx.lineWidth = 1.6 * devicePixelRatio;
        ctx.strokeStyle = m.colour;
        ctx.stroke();
      }
      ctx.restore();
    };
    const u = new uPlot({
      width: distWidth(target), height: 260, legend: { show: false },
      cursor: { drag: { x: true, y: false }, points: { show: false } },
      scales: { x: log ? { time: false, distr: 3 } : { time: false }, y: { range: [-0.02, 1.02] } },
      axes: [axis(p.xlabel, log), axis("fraction of samples", false, { size: 50 })],
      series: series, bands: bands,
      hooks: { drawClear: [drawRefs(hlines, "y"), drawRefs(vlines, "x")], draw: [drawPoints] },
    }, data, target);
    p.curves.forEach(function (c, k) {
      const li = legendItem(legend, c.label + (c.runs > 1 ? " (" + c.runs + " runs)" : ""), { colour: c.colour, width: c.width, dash: c.dash ? VARIANT_DASH : [] }, function () {
        const show = !u.series[3 * k + 1].show;
        u.batch(function () { for (let j = 1; j <= 3; j++) u.setSeries(3 * k + j, { show: show }); });
        li.classList.toggle("off", !show);
      });
    });
    [...vlines, ...hlines].forEach(function (r) { if (r.label) legendItem(legend, r.label, { colour: r.colour, width: r.width, dash: r.dash, round: true }, null); });
    page.dists.push({ claim: claimIndex, panel: panelIndex, u: u });
  }

  // --- the headline table sorts by a clicked column ------------------------------------
  function sortable(table) {
    const heads = table.querySelectorAll("thead th");
    heads.forEach(function (th, col) {
      th.addEventListener("click", function () {
        const asc = !th.classList.contains("sorted-asc");
        heads.forEach(function (h) { h.classList.remove("sorted-asc", "sorted-desc"); });
        th.classList.add(asc ? "sorted-asc" : "sorted-desc");
        const body = table.tBodies[0];
        const rows = Array.from(body.rows);
        const key = function (r) {
          const c = r.cells[col];
          if (col === 0) return c.textContent;
          const v = c.dataset.value;
          return v === "" || v == null ? null : Number(v);
        };
        rows.sort(function (a, b) {
          const x = key(a), y = key(b);
          if (x === y) return 0;
          if (x === null) return 1;
          if (y === null) return -1;
          return (x < y ? -1 : 1) * (asc ? 1 : -1);
        });
        rows.forEach(function (r) { body.appendChild(r); });
      });
    });
  }

  // --- go --------------------------------------------------------------------------------
  try {
    const data = JSON.parse(document.getElementById("checkin-data").textContent);
    page.timings = [];
    const timed = function (what, draw) { const t0 = performance.now(); draw(); page.timings.push([what, performance.now() - t0]); };
    data.figures.forEach(function (f) { timed(f.name, function () { overlay(f); }); });
    data.distributions.forEach(function (d, ci) {
      d.panels.forEach(function (p, pi) { timed("dist " + ci + "." + pi, function () { distribution(ci, pi, p); }); });
    });
    const table = document.getElementById("headline-table");
    if (table) sortable(table);
    window.addEventListener("resize", function () {
      for (const p of page.plots) {
        const frame = p.u.root.closest("figure");
        p.u.setSize({ width: width(frame, true), height: 340 });
      }
    });
  } catch (err) {
    fail(err);
  }
  page.scriptMs = performance.now() - started;
  requestAnimationFrame(function () {
    page.renderMs = performance.now() - started;
    page.readyAt = performance.now();
    page.ready = true;
    document.documentElement.dataset.ready = "1";
  });
})();
