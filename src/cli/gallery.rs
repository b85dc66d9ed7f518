//! `gallery.html`: one static page to choose a sculpture from.
//!
//! Self-contained: inline CSS and JavaScript, no network, no external
//! scripts, fonts or images beyond the batch's own previews (linked
//! relatively, so the collect folder can be copied or served as it is). One
//! card per job in job-file order: the preview (a turntable's views play
//! when the pointer is over it), name, status, the job's values of the
//! settings that vary across the batch (those that differ from `[base]` in
//! bold), bodies, size, triangles, volume, and links to its outputs,
//! preview, recipe, manifest and report. Failed and missing jobs are cards
//! too, marked, with the error. Cards sort by job order, name, bodies,
//! triangles, size, volume or any varying setting (numerically when every
//! value is a number; jobs without the value last) and filter by status, by
//! each varying setting and by a name search; everything is in the cards,
//! so the page works without JavaScript, unsorted.
//!
//! Opened as `gallery.html#selftest`, the page checks itself after loading
//! every image: each image loaded (`naturalWidth > 0`), every sort key in
//! both directions puts the cards in order, and every filter value shows
//! exactly the cards that have it; the result is written as JSON into
//! `<pre id="selftest">` (the browser test reads it with headless
//! Chromium's `--dump-dom`).
//!
//! A card's picture is the job's own preview; a job whose recipe names no
//! `preview_style` has it drawn see-through when its sculpture has more
//! than [`SEE_THROUGH_ABOVE`] copies of a part ([`card_style`]), so a dense
//! snapshot reads as the sequence it is. A picture `--collect` makes for a
//! job without a preview is drawn from the job's output file, which holds
//! no copies: opaque.

use std::fmt::Write;

use futurist::render::Style;

use super::collect::{Entry, Index};

/// Copies of a part above which a batch job's preview (its card's
/// picture) is drawn see-through when its recipe names no style.
pub(crate) const SEE_THROUGH_ABOVE: usize = 8;

/// The style of a batch job's preview: the one its recipe `asked` for,
/// else see-through for a sculpture with more than [`SEE_THROUGH_ABOVE`]
/// `copies` of a part, else opaque.
pub(crate) fn card_style(asked: Option<Style>, copies: usize) -> Style {
    asked.unwrap_or(if copies > SEE_THROUGH_ABOVE {
        Style::SeeThrough
    } else {
        Style::Opaque
    })
}

/// Escapes text for HTML content and attribute values.
fn esc(s: &str) -> String {
    futurist::mesh::formats::escape_markup(s, "&#39;")
}

/// A relative path as a URL: every byte but unreserved characters and `/`
/// percent-encoded.
fn href(path: &str) -> String {
    let mut out = String::new();
    for b in path.bytes() {
        if b.is_ascii_alphanumeric() || b"-._~/".contains(&b) {
            out.push(b as char);
        } else {
            let _ = write!(out, "%{b:02X}");
        }
    }
    out
}

/// `12345` -> `12 345`.
fn grouped(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push('\u{202F}');
        }
        out.push(c);
    }
    out
}

/// The last part of a path, for a link's text.
fn file_name(path: &str) -> &str {
    path.rsplit('/').next().unwrap_or(path)
}

const STYLE: &str = r#"
:root { --ink: #1e1e22; --dim: #6b6b72; --line: #dedbd4; --ok: #2e7d4f; --bad: #b3261e; --stale: #b76e00; }
* { box-sizing: border-box; }
body { margin: 0; font: 14px/1.4 system-ui, -apple-system, "Segoe UI", sans-serif; color: var(--ink); background: #f6f4f0; }
header { padding: 16px 20px 8px; }
h1 { font-size: 20px; margin: 0 0 4px; }
.summary { color: var(--dim); margin: 0; }
.banner { margin: 8px 0 0; padding: 8px 12px; background: #fff3e0; border: 1px solid #f0c080; border-radius: 6px; }
#controls { position: sticky; top: 0; z-index: 2; display: flex; flex-wrap: wrap; gap: 8px 14px; align-items: center;
  padding: 8px 20px; background: #f6f4f0ee; border-bottom: 1px solid var(--line); }
#controls label { color: var(--dim); }
select, input, button { font: inherit; }
#shown { margin-left: auto; color: var(--dim); }
main { display: grid; grid-template-columns: repeat(auto-fill, minmax(250px, 1fr)); gap: 14px; padding: 16px 20px 40px; }
.card { background: #fff; border: 1px solid var(--line); border-radius: 8px; overflow: hidden; display: flex; flex-direction: column; }
.card[hidden] { display: none; }
.card.failed { border-color: var(--bad); }
.card.stale { border-color: var(--stale); }
.pic { position: relative; aspect-ratio: 1; background: #eceae5; display: flex; align-items: center; justify-content: center; }
.pic img { width: 100%; height: 100%; object-fit: contain; display: none; }
.pic img.on { display: block; }
.pic .none { color: var(--dim); font-weight: 600; letter-spacing: .08em; }
.card.failed .pic { background: #f7dcda; }
.card.failed .pic .none { color: var(--bad); }
.tt { position: absolute; right: 6px; bottom: 6px; font-size: 11px; background: #0008; color: #fff; padding: 1px 6px; border-radius: 8px; }
.body { padding: 10px 12px 12px; display: flex; flex-direction: column; gap: 6px; }
h2 { font-size: 15px; margin: 0; display: flex; gap: 6px; align-items: baseline; word-break: break-all; }
.badge { font-size: 11px; text-transform: uppercase; letter-spacing: .06em; padding: 1px 6px; border-radius: 8px; color: #fff; background: var(--ok); }
.failed .badge { background: var(--bad); } .missing .badge { background: var(--dim); } .stale .badge { background: var(--stale); }
dl { display: grid; grid-template-columns: auto 1fr; gap: 0 10px; margin: 0; }
dt { color: var(--dim); } dd { margin: 0; word-break: break-all; } dd.differs { font-weight: 600; }
.facts { margin: 0; color: var(--ink); }
.error { margin: 0; color: var(--bad); font-size: 12px; word-break: break-word; }
.links { margin: 0; display: flex; flex-wrap: wrap; gap: 4px 10px; font-size: 12px; }
.links a { color: #1a5fb4; }
#selftest { display: none; }
"#;

const SCRIPT: &str = r#"
(function () {
  const main = document.querySelector('main');
  const cards = Array.from(main.querySelectorAll('.card'));
  const sortSel = document.getElementById('sort');
  const dirBtn = document.getElementById('dir');
  const filters = Array.from(document.querySelectorAll('select.filter'));
  const q = document.getElementById('q');
  const shown = document.getElementById('shown');
  let ascending = true;
  const val = (c, key) => c.getAttribute('data-' + key);
  const numeric = {};
  function isNumericKey(key) {
    if (!(key in numeric)) {
      numeric[key] = cards.every(c => { const v = val(c, key); return v === null || v === '' || isFinite(Number(v)); });
    }
    return numeric[key];
  }
  // Order of a and b by key: values missing last whatever the direction, ties by job order.
  function compare(a, b, key, asc) {
    const va = val(a, key), vb = val(b, key);
    const ma = va === null || va === '', mb = vb === null || vb === '';
    if (ma !== mb) return ma ? 1 : -1;
    let d = 0;
    if (!ma) {
      if (isNumericKey(key)) d = Number(va) - Number(vb);
      else d = va < vb ? -1 : va > vb ? 1 : 0;
      if (!asc) d = -d;
    }
    return d !== 0 ? d : Number(val(a, 'index')) - Number(val(b, 'index'));
  }
  function sort() {
    const key = sortSel.value;
    const order = cards.slice().sort((a, b) => compare(a, b, key, ascending));
    for (const c of order) main.appendChild(c);
  }
  function filter() {
    const text = q.value.trim().toLowerCase();
    let n = 0;
    for (const c of cards) {
      let show = filters.every(f => f.value === '' || (val(c, f.dataset.key) ?? '') === f.value);
      if (text && !val(c, 'name').toLowerCase().includes(text)) show = false;
      c.hidden = !show;
      if (show) n++;
    }
    shown.textContent = n + ' of ' + cards.length + ' shown';
  }
  sortSel.addEventListener('change', sort);
  dirBtn.addEventListener('click', () => { ascending = !ascending; dirBtn.textContent = ascending ? '\u2191' : '\u2193'; sort(); });
  for (const f of filters) f.addEventListener('change', filter);
  q.addEventListener('input', filter);
  // Turntables play while the pointer is over them.
  for (const pic of document.querySelectorAll('.pic.turntable')) {
    const frames = Array.from(pic.querySelectorAll('img'));
    let timer = null, k = 0;
    pic.addEventListener('mouseenter', () => {
      timer = setInterval(() => { frames[k].classList.remove('on'); k = (k + 1) % frames.length; frames[k].classList.add('on'); }, 350);
    });
    pic.addEventListener('mouseleave', () => { clearInterval(timer); });
  }
  sort(); filter();

  async function selftest() {
    const out = { cards: cards.length, images: 0, images_loaded: 0, broken_images: [], sort_checks: 0, sort_failures: [],
                  filter_checks: 0, filter_failures: [], statuses: {} };
    const imgs = Array.from(document.images);
    for (const i of imgs) i.loading = 'eager';
    await Promise.all(imgs.map(i => i.complete ? null : new Promise(r => { i.addEventListener('load', r); i.addEventListener('error', r); })));
    out.images = imgs.length;
    for (const i of imgs) { if (i.complete && i.naturalWidth > 0) out.images_loaded++; else out.broken_images.push(i.getAttribute('src')); }
    for (const c of cards) { const s = val(c, 'status'); out.statuses[s] = (out.statuses[s] || 0) + 1; }
    // Sorting: every key, both directions: each neighbouring pair in order.
    for (const opt of Array.from(sortSel.options)) {
      for (const asc of [true, false]) {
        sortSel.value = opt.value; ascending = asc; sort();
        const order = Array.from(main.querySelectorAll('.card'));
        out.sort_checks++;
        if (order.length !== cards.length) { out.sort_failures.push(opt.value + ': cards lost'); continue; }
        for (let k = 1; k < order.length; k++) {
          const a = order[k - 1], b = order[k], key = opt.value;
          const va = val(a, key), vb = val(b, key);
          const ma = va === null || va === '', mb = vb === null || vb === '';
          let bad = ma && !mb;
          if (!ma && !mb) {
            const d = isNumericKey(key) ? Number(va) - Number(vb) : (va < vb ? -1 : va > vb ? 1 : 0);
            bad = asc ? d > 0 : d < 0;
          }
          if (bad) { out.sort_failures.push(key + (asc ? ' up' : ' down') + ': ' + va + ' before ' + vb); break; }
        }
      }
    }
    sortSel.value = 'index'; ascending = true; sort();
    // Filtering: every value of every filter shows exactly the cards with it.
    for (const f of filters) {
      for (const opt of Array.from(f.options)) {
        if (opt.value === '') continue;
        for (const g of filters) g.value = '';
        f.value = opt.value; filter();
        out.filter_checks++;
        const want = cards.filter(c => (val(c, f.dataset.key) ?? '') === opt.value);
        const visible = cards.filter(c => !c.hidden);
        if (want.length === 0 || want.length !== visible.length || !want.every(c => !c.hidden)) {
          out.filter_failures.push(f.dataset.key + '=' + opt.value + ': ' + visible.length + ' shown, ' + want.length + ' expected');
        }
      }
    }
    for (const g of filters) g.value = '';
    if (cards.length) {
      q.value = val(cards[0], 'name'); filter(); out.filter_checks++;
      if (cards[0].hidden) out.filter_failures.push('name search hides ' + q.value);
      q.value = '\u0000no such name\u0000'; filter(); out.filter_checks++;
      if (cards.some(c => !c.hidden)) out.filter_failures.push('a search for nothing shows cards');
      q.value = ''; filter();
    }
    out.pass = out.images === out.images_loaded && out.sort_failures.length === 0 && out.filter_failures.length === 0;
    const pre = document.getElementById('selftest');
    pre.textContent = JSON.stringify(out);
    document.body.setAttribute('data-selftest', out.pass ? 'pass' : 'fail');
  }
  if (location.hash === '#selftest') {
    if (document.readyState === 'complete') selftest(); else window.addEventListener('load', selftest);
  }
})();
"#;

/// One card: its opening tag with the sort and filter keys, the picture,
/// then the name, the varying settings, the mesh's facts, the error and the
/// links.
fn card(out: &mut String, e: &Entry, index: &Index) {
    let facts = e.mesh.as_ref();
    let size: Option<Vec<f64>> = facts
        .and_then(|m| m["size_mm"].as_array())
        .map(|a| a.iter().filter_map(|v| v.as_f64()).collect());
    card_tag(out, e, size.as_deref());
    card_picture(out, e);
    out.push_str("</div>\n<div class=\"body\">\n");
    let _ = writeln!(
        out,
        "<h2>{} <span class=\"badge\">{}</span></h2>",
        esc(&e.name),
        e.status
    );
    card_settings(out, e, index);
    if let Some(m) = facts {
        card_facts(out, m, size.as_deref());
    }
    if let Some(d) = &e.detail {
        let _ = writeln!(out, "<p class=\"error\">{}</p>", esc(d));
    }
    card_links(out, e);
    out.push_str("</p>\n</div>\n</article>\n");
}

/// A card's `<article>` tag: its status, and the values it sorts and
/// filters by as `data-` attributes (`size` the longest side of `size`).
fn card_tag(out: &mut String, e: &Entry, size: Option<&[f64]>) {
    let num = |k: &str| e.mesh.as_ref().and_then(|m| m[k].as_f64());
    let longest = size.map(|s| s.iter().copied().fold(0.0, f64::max));
    let _ = write!(
        out,
        "<article class=\"card {}\" data-index=\"{}\" data-name=\"{}\" data-status=\"{}\"",
        e.status,
        e.index,
        esc(&e.name),
        e.status
    );
    for (k, v) in [
        ("bodies", num("bodies").map(|v| format!("{v}"))),
        ("triangles", num("triangles").map(|v| format!("{v}"))),
        ("size", longest.map(|v| format!("{v:.2}"))),
        ("volume", num("volume_mm3").map(|v| format!("{v:.1}"))),
    ] {
        if let Some(v) = v {
            let _ = write!(out, " data-{k}=\"{v}\"");
        }
    }
    for (k, v) in &e.settings {
        let _ = write!(out, " data-s-{}=\"{}\"", esc(k), esc(v));
    }
    out.push_str(">\n");
}

/// A card's picture (a turntable's views, the first shown), or what
/// stands in for it; leaves its `<div>` open.
fn card_picture(out: &mut String, e: &Entry) {
    let frames = &e.preview;
    let _ = write!(
        out,
        "<div class=\"pic{}\">",
        if frames.len() > 1 { " turntable" } else { "" }
    );
    if frames.is_empty() || e.status == "failed" || e.status == "missing" {
        let label = match e.status {
            "failed" => "FAILED",
            "missing" => "NOT RUN YET",
            _ => "NO PREVIEW",
        };
        let _ = write!(out, "<span class=\"none\">{label}</span>");
        return;
    }
    for (k, f) in frames.iter().enumerate() {
        let _ = write!(
            out,
            "<img src=\"{}\" alt=\"{}{}\" loading=\"lazy\"{}>",
            esc(&href(&f.path)),
            esc(&e.name),
            if frames.len() > 1 {
                format!(", view {}", k + 1)
            } else {
                String::new()
            },
            if k == 0 { " class=\"on\"" } else { "" }
        );
    }
    if frames.len() > 1 {
        let _ = write!(
            out,
            "<span class=\"tt\">turntable · {}</span>",
            frames.len()
        );
    }
}

/// A card's values of the varying settings, those that differ from
/// `[base]` marked.
fn card_settings(out: &mut String, e: &Entry, index: &Index) {
    if e.settings.is_empty() {
        return;
    }
    out.push_str("<dl>");
    for (k, v) in &e.settings {
        let differs = index.base.get(k) != Some(v);
        let _ = write!(
            out,
            "<dt>{}</dt><dd{}>{}</dd>",
            esc(k),
            if differs { " class=\"differs\"" } else { "" },
            esc(v)
        );
    }
    out.push_str("</dl>\n");
}

/// A card's line of mesh facts `m`: bodies, size, triangles, volume.
fn card_facts(out: &mut String, m: &serde_json::Value, size: Option<&[f64]>) {
    let bodies = m["bodies"].as_u64().unwrap_or(0);
    let size = size
        .map(|s| {
            s.iter()
                .map(|v| format!("{v:.1}"))
                .collect::<Vec<_>>()
                .join(" × ")
        })
        .unwrap_or_default();
    let _ = writeln!(
        out,
        "<p class=\"facts\">{bodies} bod{} · {size} mm · {} triangles · {} mm³</p>",
        if bodies == 1 { "y" } else { "ies" },
        grouped(m["triangles"].as_u64().unwrap_or(0)),
        grouped(m["volume_mm3"].as_f64().unwrap_or(0.0).max(0.0).round() as u64)
    );
}

/// A card's links: its outputs, preview, recipe, manifest, failure record
/// and report; leaves its `<p>` open.
fn card_links(out: &mut String, e: &Entry) {
    out.push_str("<p class=\"links\">");
    let link = |out: &mut String, path: &str, text: &str| {
        let _ = write!(out, "<a href=\"{}\">{}</a>", esc(&href(path)), esc(text));
    };
    for o in e.outputs.iter().filter(|o| o.sha256.is_some()) {
        link(out, &o.path, file_name(&o.path));
    }
    if let Some(f) = e.preview.first() {
        link(out, &f.path, "preview");
    }
    link(out, &e.recipe_file, "recipe");
    for (p, text) in [
        (&e.manifest, "manifest"),
        (&e.failure_record, "failure"),
        (&e.report, "report"),
    ] {
        if let Some(p) = p {
            link(out, p, text);
        }
    }
}

/// The page: its header, the controls, a card per job, the self-test.
pub fn page(index: &Index) -> String {
    let c = &index.counts;
    let mut out = String::new();
    page_header(&mut out, index);
    out.push_str("<div id=\"controls\">\n");
    sort_control(&mut out, index);
    filter_controls(&mut out, index);
    let _ = writeln!(
        out,
        "<label>Name <input id=\"q\" type=\"search\" placeholder=\"contains\"></label>\n<span id=\"shown\">{} of {} shown</span>\n</div>\n<main>",
        c.jobs, c.jobs
    );
    for e in &index.jobs {
        card(&mut out, e, index);
    }
    let _ = write!(
        out,
        "</main>\n<pre id=\"selftest\"></pre>\n<script>{SCRIPT}</script>\n</body>\n</html>\n"
    );
    out
}

/// The page's head and its header: the title, the counts, and a banner
/// when the batch is not finished.
fn page_header(out: &mut String, index: &Index) {
    let c = &index.counts;
    let title = format!("futurist batch {}", index.batch);
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<header>\n<h1>{}</h1>\n",
        esc(&title),
        esc(&title)
    );
    let _ = writeln!(
        out,
        "<p class=\"summary\">{} jobs: {} ok, {} failed, {} missing, {} stale · <a href=\"index.json\">index.json</a> · <a href=\"contact-sheet.png\">contact sheet</a> · futurist {}</p>",
        c.jobs, c.ok, c.failed, c.missing, c.stale, index.futurist
    );
    if !index.complete {
        let _ = writeln!(
            out,
            "<p class=\"banner\">This batch is not finished: {} of {} jobs are not ok ({} failed, {} missing, {} stale). Run the shards again with <code>--resume</code>, then <code>--collect</code>.</p>",
            c.jobs - c.ok,
            c.jobs,
            c.failed,
            c.missing,
            c.stale
        );
    }
    out.push_str("</header>\n");
}

/// The sort control: the cards' facts and each varying setting, and the
/// direction's button.
fn sort_control(out: &mut String, index: &Index) {
    out.push_str("<label>Sort <select id=\"sort\">");
    let mut sort_keys: Vec<(String, String)> = [
        ("index", "job order"),
        ("name", "name"),
        ("bodies", "bodies"),
        ("triangles", "triangles"),
        ("size", "size"),
        ("volume", "volume"),
    ]
    .iter()
    .map(|(k, t)| (k.to_string(), t.to_string()))
    .collect();
    sort_keys.extend(index.settings.iter().map(|k| (format!("s-{k}"), k.clone())));
    for (k, t) in &sort_keys {
        let _ = write!(out, "<option value=\"{}\">{}</option>", esc(k), esc(t));
    }
    out.push_str("</select></label> <button id=\"dir\" type=\"button\" title=\"direction\">\u{2191}</button>\n");
}

/// Filters: status, then each varying setting, with the values present
/// (numerically sorted when they are numbers).
fn filter_controls(out: &mut String, index: &Index) {
    let mut statuses: Vec<&str> = index.jobs.iter().map(|e| e.status).collect();
    statuses.sort();
    statuses.dedup();
    let mut filter = |key: &str, label: &str, values: Vec<String>| {
        let _ = write!(
            out,
            "<label>{} <select class=\"filter\" data-key=\"{}\"><option value=\"\">all</option>",
            esc(label),
            esc(key)
        );
        for v in values {
            let _ = write!(out, "<option>{}</option>", esc(&v));
        }
        out.push_str("</select></label>\n");
    };
    filter(
        "status",
        "status",
        statuses.iter().map(|s| s.to_string()).collect(),
    );
    for k in &index.settings {
        let mut values: Vec<String> = index
            .jobs
            .iter()
            .filter_map(|e| e.settings.get(k).cloned())
            .collect();
        values.sort_by(|a, b| match (a.parse::<f64>(), b.parse::<f64>()) {
            (Ok(x), Ok(y)) => x.total_cmp(&y),
            _ => a.cmp(b),
        });
        values.dedup();
        filter(&format!("s-{k}"), k, values);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escaping_and_links() {
        assert_eq!(
            esc("<a href=\"x\">&'"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&#39;"
        );
        assert_eq!(href("out/a b#1.stl"), "out/a%20b%231.stl");
        assert_eq!(href("../é.png"), "../%C3%A9.png");
        assert_eq!(grouped(1234567), "1\u{202F}234\u{202F}567");
        assert_eq!(grouped(12), "12");
    }
}
