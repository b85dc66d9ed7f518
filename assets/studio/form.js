// The settings form, generated from the library's schema (GET /api/schema,
// the JSON `futurist settings --json` prints): a fieldset per group, a
// control per setting by its kind, the library's defaults as placeholders
// and its bounds and help as hints. Nothing about a setting is written here.

const PAGE_LESS = new Set(['files', 'placement']);

// The default the schema gives `s` under technique `tech`, as text.
export function defaultOf(s, tech, techniques) {
  const d = s.defaults || {};
  if (tech in d) return String(d[tech]);
  const entries = Object.values(d);
  if (!techniques.includes(s.group) && entries.length === 1) return String(entries[0]);
  return s.default_text || '';
}

function hint(s) {
  const parts = [s.help];
  if (s.minimum !== undefined && s.minimum !== null) parts.push(`minimum ${s.minimum}${s.minimum_exclusive ? ' (exclusive)' : ''}`);
  if (s.maximum !== undefined && s.maximum !== null) parts.push(`maximum ${s.maximum}${s.maximum_exclusive ? ' (exclusive)' : ''}`);
  if (s.excludes) parts.push(`instead of ${s.excludes}`);
  if (s.requires) parts.push(`with ${s.requires}`);
  return parts.join('; ');
}

export class SettingsForm {
  constructor(form, schema, onChange) {
    this.form = form;
    this.schema = schema;
    this.techniques = schema.techniques;
    this.onChange = onChange;
    this.fields = new Map();
    this.groups = new Map();
    this.build();
  }

  build() {
    for (const s of this.schema.settings) {
      if (PAGE_LESS.has(s.group) || s.hidden) continue;
      let set = this.groups.get(s.group);
      if (!set) {
        set = document.createElement('fieldset');
        set.dataset.group = s.group;
        const legend = document.createElement('legend');
        legend.textContent = s.group;
        set.append(legend);
        this.form.append(set);
        this.groups.set(s.group, set);
      }
      set.append(this.field(s));
    }
    this.refresh();
  }

  field(s) {
    const div = document.createElement('div');
    div.className = 'field';
    div.dataset.key = s.key;
    const label = document.createElement('label');
    label.textContent = s.key;
    label.title = hint(s);
    let input;
    if (s.kind === 'flag') {
      input = document.createElement('input');
      input.type = 'checkbox';
    } else if (s.kind === 'choice') {
      input = document.createElement('select');
      input.append(new Option('', ''));
      for (const c of s.choices) input.append(new Option(c, c));
    } else {
      input = document.createElement('input');
      input.type = 'text';
    }
    input.name = s.key;
    input.title = hint(s);
    input.addEventListener('change', () => {
      if (s.key === 'technique') this.refresh();
      this.onChange(s.key);
    });
    const error = document.createElement('div');
    error.className = 'error';
    div.append(label, input, error);
    this.fields.set(s.key, { s, input, div, error });
    return div;
  }

  technique() {
    const t = this.fields.get('technique');
    return (t && t.input.value) || defaultOf(t ? t.s : {}, this.techniques[0], this.techniques) || this.techniques[0];
  }

  // Shows the current technique's group only, and every default for it.
  refresh() {
    const tech = this.technique();
    for (const [group, set] of this.groups) {
      set.hidden = this.techniques.includes(group) && group !== tech;
    }
    for (const { s, input } of this.fields.values()) {
      const d = defaultOf(s, tech, this.techniques);
      if (s.kind === 'choice') input.options[0].textContent = d ? `(${d})` : '(default)';
      else if (s.kind !== 'flag') input.placeholder = d;
    }
  }

  // The settings given (empty fields take the library's default).
  values() {
    const out = {};
    for (const [key, { s, input }] of this.fields) {
      if (s.kind === 'flag') {
        if (input.checked) out[key] = true;
      } else if (input.value.trim() !== '') {
        out[key] = input.value.trim();
      }
    }
    return out;
  }

  set(values) {
    for (const [key, { s, input }] of this.fields) {
      const v = values[key];
      if (s.kind === 'flag') input.checked = v === true;
      else input.value = v === undefined || v === null ? '' : String(v);
    }
    this.refresh();
  }

  // The library's message beside each refused setting; the rest returned.
  showErrors(errors) {
    const rest = [];
    for (const f of this.fields.values()) {
      f.error.textContent = '';
      f.div.classList.remove('invalid');
    }
    for (const e of errors || []) {
      const f = this.fields.get(e.key);
      if (f) {
        f.error.textContent = e.message;
        f.div.classList.add('invalid');
      } else {
        rest.push(e.message);
      }
    }
    return rest;
  }
}
