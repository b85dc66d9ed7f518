// futurist studio's page: the settings form (from the library's schema),
// a debounced preview on every change (a newer one cancels the older on the
// server), the 3D view, the check's verdict, undo, recipes and export.
// For tests it shows its state as data- attributes: #view's data-state
// (idle|running|done|error), data-triangles, data-components, data-bodies,
// data-printable, data-coloured, data-thin(-found) and data-thickened(-found)
// (the overlays' points drawn and found); #anim's data-frames; body's data-job, data-export-state, data-export-files.
import { SettingsForm } from './form.js';
import { View } from './view.js';
import { Player } from './anim.js';

const token = new URLSearchParams(location.search).get('token') || '';
const client = (crypto.randomUUID ? crypto.randomUUID() : String(Math.random()).slice(2)).replace(/[^A-Za-z0-9-]/g, '');
const $ = (id) => document.getElementById(id);
const viewEl = $('view');

async function api(path, body, text) {
  const init = { headers: { 'x-futurist-token': token } };
  if (body !== undefined) {
    init.method = 'POST';
    init.headers['content-type'] = text ? 'text/plain' : 'application/json';
    init.body = text ? body : JSON.stringify(body);
  }
  const r = await fetch(path, init);
  const kind = r.headers.get('content-type') || '';
  const data = kind.includes('json') ? await r.json() : await r.arrayBuffer();
  const times = r.headers.get('x-futurist-times');
  return { status: r.status, ok: r.ok, data, times: times ? times.split(',').map(Number) : null };
}

const state = { form: null, view: null, player: null, a: null, aView: null, glb: null, shown: {}, undo: [], last: {}, timer: 0, seq: 0 };

function list(el, items) {
  el.replaceChildren(...(items || []).map((t) => { const li = document.createElement('li'); li.textContent = t; return li; }));
}

function setState(s) { viewEl.dataset.state = s; }

function changed() {
  state.undo.push(state.last);
  state.last = state.form.values();
  $('undo').disabled = state.undo.length === 0;
  schedule();
}

function schedule() {
  clearTimeout(state.timer);
  state.timer = setTimeout(preview, 350);
}

async function preview() {
  const seq = ++state.seq;
  setState('running');
  const settings = state.form.values();
  const r = await api('/api/preview', { client, file: $('file').value, settings });
  if (seq !== state.seq) return; // a newer preview is on its way
  if (r.status === 409) return;
  const rest = state.form.showErrors(r.data.errors || []);
  if (!r.ok) {
    $('verdict').textContent = rest.join('; ') || r.data.error || `refused (${r.status})`;
    setState('error');
    return;
  }
  const glb = await api(r.data.glb);
  if (seq !== state.seq) return;
  if (!glb.ok) { setState('error'); return; }
  const shown = await state.view.show(glb.data.slice(0), settings.bed);
  state.glb = glb.data;
  state.shown = settings;
  $('keep').disabled = false;
  const rep = r.data.report;
  viewEl.dataset.triangles = shown.triangles;
  viewEl.dataset.components = shown.components;
  viewEl.dataset.coloured = shown.coloured;
  viewEl.dataset.bodies = rep.bodies;
  viewEl.dataset.printable = rep.printable;
  const { thin, thickened } = rep;
  viewEl.dataset.thin = state.view.showPoints('thin', thin.points_mm, 0xff3b30);
  viewEl.dataset.thinFound = thin.found;
  viewEl.dataset.thickened = state.view.showPoints('thickened', thickened.points_mm, 0xffa020);
  viewEl.dataset.thickenedFound = thickened.found;
  const mm = (t) => (t == null ? '' : `, from walls of ${t.toFixed(2)} mm`);
  $('thin').textContent = thin.found === 0
    ? 'no wall thinner than min_wall'
    : `thin walls (red): ${thin.found} places, down to ${thin.thinnest_mm.toFixed(2)} mm`;
  $('thickened').textContent = thickened.found === 0
    ? 'thickening changed nothing'
    : `thickened (orange): ${thickened.found} vertices of the solid are where thickening grew it${mm(thickened.thinnest_mm)}`;
  document.body.dataset.job = r.data.job;
  $('verdict').textContent = rep.verdict;
  $('bodies').textContent = `${rep.bodies} bod${rep.bodies === 1 ? 'y' : 'ies'} (the view counts ${shown.components})`;
  list($('skipped'), r.data.skipped);
  list($('warnings'), [...rep.problems, ...rep.warnings]);
  state.player.setMarks([...new Set(rep.times)].sort((a, b) => a - b));
  showDiff();
  setState('done');
}

// Compare: the sculpture kept as A beside the current one, and their
// settings' differences.
async function keepAsA() {
  if (!state.glb) return;
  $('view-a').hidden = false;
  if (!state.aView) state.aView = new View($('view-a'));
  const shown = await state.aView.show(state.glb.slice(0), state.shown.bed);
  $('view-a').dataset.components = shown.components;
  state.a = { ...state.shown };
  state.view.resize();
  showDiff();
}

function showDiff() {
  if (!state.a) return;
  const now = state.shown;
  const keys = [...new Set([...Object.keys(state.a), ...Object.keys(now)])].sort();
  const lines = keys.filter((k) => state.a[k] !== now[k]).map((k) => `${k}: ${state.a[k] ?? '(default)'} (A) → ${now[k] ?? '(default)'}`);
  list($('diff'), lines.length ? lines : ['A has the same settings']);
  $('diff').dataset.count = lines.length;
}

// A [sweep] from the page: a contact grid of previews, one per combination
// of one or two settings' values; any cell can be opened into the form.
function sweepAsk() {
  const sweep = {};
  for (const k of [1, 2]) {
    const key = $(`sweep-key-${k}`).value.trim();
    const values = $(`sweep-values-${k}`).value.split(',').map((v) => v.trim()).filter((v) => v);
    if (key && values.length) sweep[key] = values;
  }
  return sweep;
}

async function sweepNow() {
  const grid = $('grid');
  grid.dataset.state = 'running';
  $('sweep-result').textContent = 'sweeping…';
  const base = state.form.values();
  const r = await api('/api/sweep', { client, file: $('file').value, settings: base, sweep: sweepAsk() });
  if (!r.ok) {
    $('sweep-result').textContent = (r.data.errors || []).map((e) => `${e.key}: ${e.message}`).join('; ') || r.data.error;
    grid.dataset.state = 'error';
    return;
  }
  grid.replaceChildren();
  let agree = 0;
  for (const c of r.data.cells) {
    const cell = document.createElement('div');
    cell.className = 'cell';
    const box = document.createElement('div');
    const caption = document.createElement('div');
    const open = document.createElement('button');
    open.type = 'button';
    open.textContent = 'open';
    open.onclick = () => { state.form.set(c.settings); changed(); };
    cell.append(box, caption, open);
    grid.append(cell);
    const view = new View(box);
    const glb = await api(c.glb);
    const shown = await view.show(glb.data, c.settings.bed);
    if (shown.components === c.report.bodies) agree++;
    const swept = Object.keys(sweepAsk()).map((k) => `${k}=${c.settings[k]}`).join(' ');
    caption.textContent = `${swept}: ${c.report.bodies} bod${c.report.bodies === 1 ? 'y' : 'ies'}${c.report.printable ? '' : ', NOT printable'}`;
  }
  $('sweep-result').textContent = `${r.data.cells.length} sculptures`;
  grid.dataset.cells = r.data.cells.length;
  grid.dataset.agree = agree;
  grid.dataset.state = 'done';
}

function showProgress(bar, label, slot) {
  const running = slot && (slot.state === 'running' || slot.state === 'queued');
  bar.style.width = running ? `${Math.round(100 * (slot.fraction ?? 0.5))}%` : '0';
  if (label) label.textContent = running ? `${slot.stage || slot.state}` : '';
}

function progressStream() {
  const events = new EventSource(`/api/progress?client=${client}&token=${token}`);
  events.onmessage = (e) => {
    const p = JSON.parse(e.data);
    showProgress($('bar'), $('stage'), p.preview);
    showProgress($('export-bar'), null, p.export && p.export.state === 'running' ? p.export : p.sweep);
  };
}

async function exportNow() {
  const formats = [...document.querySelectorAll('#export-formats input:checked')].map((i) => i.value);
  document.body.dataset.exportState = 'running';
  $('export-result').textContent = 'exporting…';
  const r = await api('/api/export', { client, file: $('file').value, settings: state.form.values(), name: $('export-name').value, formats });
  if (!r.ok) {
    const rest = state.form.showErrors(r.data.errors || []);
    $('export-result').textContent = rest.join('; ') || r.data.error;
    document.body.dataset.exportState = 'error';
    return;
  }
  $('export-result').textContent = `wrote ${r.data.files.join(', ')}: ${r.data.verdicts.join('; ')}`;
  document.body.dataset.exportFiles = r.data.files.join(',');
  document.body.dataset.exportState = 'done';
}

async function openRecipe(file) {
  const r = await api('/api/recipe', await file.text(), true);
  $('recipe-error').textContent = r.ok ? '' : (r.data.errors || []).map((e) => e.message).join('; ');
  if (!r.ok) return;
  state.form.set(r.data.settings);
  changed();
}

// The animation: a .glb as it is, any other input as the library poses
// it (frames, their times in a header), clip by clip.
async function playInput(clip) {
  const file = encodeURIComponent($('file').value);
  const r = await api(`/api/animation?file=${file}${clip === undefined ? '' : `&clip=${clip}`}`);
  $('anim-note').textContent = r.ok
    ? `the animation${r.times ? ' as the library poses it' : ''}, with the sampled poses as ghosts`
    : r.data.error;
  if (!r.ok) return;
  if (r.times) await state.player.loadFrames(r.data, r.times, clip || 0);
  else await state.player.load(r.data);
}

async function showInput() {
  playInput().catch((e) => { $('anim-note').textContent = String(e); });
  const r = await api(`/api/inspect?file=${encodeURIComponent($('file').value)}`);
  state.player.setClips(r.ok ? r.data.clips : []);
  $('summary').textContent = r.ok
    ? `${r.data.source.format}; ${r.data.parts.length} part(s); clips: ${r.data.clips.map((c) => `${c.name || c.index} ${c.duration.toFixed(2)} s`).join(', ') || 'none'}`
    : r.data.error;
}

async function main() {
  const [schema, studio] = await Promise.all([api('/api/schema'), api('/api/studio')]);
  for (const f of studio.data.files) $('file').append(new Option(f, f));
  for (const f of studio.data.formats) {
    const label = document.createElement('label');
    const box = document.createElement('input');
    box.type = 'checkbox'; box.value = f; box.checked = f === 'stl';
    label.append(box, ` ${f} `);
    $('export-formats').append(label);
  }
  state.view = new View(viewEl);
  state.player = new Player($('anim'), { clip: $('clip'), play: $('play'), time: $('time'), marks: $('marks'), label: $('time-label') });
  state.player.reload = (k) => playInput(k).catch((e) => { $('anim-note').textContent = String(e); });
  state.form = new SettingsForm($('settings'), schema.data, changed);
  state.last = state.form.values();
  $('undo').onclick = () => {
    if (!state.undo.length) return;
    state.last = state.undo.pop();
    state.form.set(state.last);
    $('undo').disabled = state.undo.length === 0;
    schedule();
  };
  $('file').onchange = () => { showInput(); schedule(); };
  $('open-recipe').onchange = (e) => e.target.files[0] && openRecipe(e.target.files[0]);
  $('export').onclick = exportNow;
  $('sweep').onclick = () => sweepNow().catch((e) => { $('sweep-result').textContent = String(e); });
  $('keep').onclick = () => keepAsA().catch((e) => { $('verdict').textContent = String(e); });
  progressStream();
  showInput();
  schedule();
}

main().catch((e) => { setState('error'); $('verdict').textContent = String(e); });
