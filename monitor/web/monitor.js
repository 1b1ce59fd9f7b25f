// The MARIE monitor's page (docs/monitor.md). It reads the tree's structure
// once (/api/structure), then either a live run's stream (/api/events:
// a snapshot, then one batch of trace events per tick) or a finished run's
// whole trace (/api/replay), and applies the same trace events in both.
'use strict';

const MAX_ROWS = 3000;     // rows drawn at once: the rest stays collapsed or paged
const CHILD_PAGE = 200;    // children shown before a "more" line
const TIMELINE_ROWS = 400; // events listed
const RENDER_EVERY_MS = 100;

const $ = (id) => document.getElementById(id);
let structure = null;
let model = null;
let lastSeq = 0;
let ended = false;
let paused = false;
let renderQueued = false;
let treeDirty = true;
const dirtyRows = new Set();
let changedFlags = new Set();
let newTimeline = [];

// ------------------------------------------------------------------ model

function emptyModel() {
  return {
    nodes: [], byPath: new Map(), flags: new Map(), flagOrder: [],
    t: 0, mission: null, path: [], echoes: [], at: null, timeline: [],
  };
}

function addNode(m, parent, name, kind, cond, inserted) {
  const id = m.nodes.length;
  const p = parent < 0 ? null : m.nodes[parent];
  const node = {
    id, parent, name, kind, cond, inserted, children: [], state: 'waiting', reason: '',
    note: '', path: p ? p.path + '/' + name : name, depth: p ? p.depth + 1 : 0,
    expanded: !p || p.depth < 1, shown: CHILD_PAGE,
  };
  m.nodes.push(node);
  m.byPath.set(node.path, id);
  if (p) p.children.push(id);
  return id;
}

// Adds a tree of /api/structure (rows [parent, name, kind, initial, during,
// final, turn_on, turn_off]) under `parent`; the first row's name may be replaced.
function addTree(m, rows, parent, rootName, inserted) {
  const ids = [];
  rows.forEach((r, i) => {
    const under = r[0] < 0 ? parent : ids[r[0]];
    const cond = { initial: r[3], during: r[4], final: r[5], on: r[6], off: r[7] };
    ids.push(addNode(m, under, i === 0 && rootName ? rootName : r[1], r[2], cond,
      i === 0 ? inserted : null));
  });
  return ids[0];
}

function newModel() {
  const m = emptyModel();
  if (structure.tree.length) addTree(m, structure.tree, -1, null, null);
  for (const f of structure.flags) {
    m.flags.set(f.name, { value: f.initial, by: '', t: null, sensor: f.sensor });
    m.flagOrder.push(f.name);
  }
  return m;
}

// The node at `path`, made (kind unknown) when the structure lacks it: a
// replay without its plan builds the tree from the trace's paths.
function nodeAt(m, path) {
  const known = m.byPath.get(path);
  if (known !== undefined) return m.nodes[known];
  const slash = path.lastIndexOf('/');
  const parent = slash < 0 ? -1 : nodeAt(m, path.slice(0, slash)).id;
  treeDirty = true;
  return m.nodes[addNode(m, parent, path.slice(slash + 1), '', null, null)];
}

// The executor's rule: an instance is named after its macro, numbered like
// any sibling of the same name (`look_closer#2`).
function instanceName(m, parent, base) {
  let same = 0;
  for (const c of parent.children) {
    const n = m.nodes[c].name;
    if (n === base || n.startsWith(base + '#')) same++;
  }
  return same ? base + '#' + (same + 1) : base;
}

function insertMacro(m, e) {
  const parent = nodeAt(m, e.node);
  const name = instanceName(m, parent, e.macro);
  const info = { macro: e.macro, step: e.step, strategy: e.strategy, goals: e.goals, t: e.t, note: e.note || '' };
  const rows = structure.macros[e.macro];
  const id = rows ? addTree(m, rows, parent.id, name, info)
    : addNode(m, parent.id, name, 'and', null, info);
  parent.expanded = true;
  treeDirty = true;
  return id;
}

function setState(node, state, reason) {
  node.state = state;
  node.reason = reason || '';
  dirtyRows.add(node.id);
}

function resetBelow(m, node) {
  const stack = [...node.children];
  while (stack.length) {
    const n = m.nodes[stack.pop()];
    if (n.state !== 'waiting') setState(n, 'waiting', '');
    for (const c of n.children) stack.push(c);
  }
}

function follow(m, node) {
  if (!$('follow').checked) return;
  for (let p = node.parent; p >= 0; p = m.nodes[p].parent) {
    if (!m.nodes[p].expanded) { m.nodes[p].expanded = true; treeDirty = true; }
  }
}

function apply(m, e, live) {
  m.t = Math.max(m.t, Math.round(e.t * 1000));
  switch (e.event) {
    case 'start': {
      const n = nodeAt(m, e.node);
      resetBelow(m, n);
      setState(n, 'running');
      if (live) follow(m, n);
      break;
    }
    case 'success': setState(nodeAt(m, e.node), 'succeeded'); break;
    case 'skip': setState(nodeAt(m, e.node), 'skipped'); break;
    case 'failure': setState(nodeAt(m, e.node), 'failed', e.reason); break;
    case 'replan': insertMacro(m, e); break;
    case 'replan_failed': {
      const n = nodeAt(m, e.node);
      n.note = 'planner has nothing for ' + e.goals.join(', ') + (e.why === 'budget' ? ' (budget used up)' : '');
      dirtyRows.add(n.id);
      break;
    }
    case 'flag': {
      const old = m.flags.get(e.flag);
      if (!old) m.flagOrder.push(e.flag);
      m.flags.set(e.flag, { value: e.value, by: e.by, t: e.t, sensor: old ? old.sensor : false });
      changedFlags.add(e.flag);
      break;
    }
    case 'mission': m.mission = e; break;
  }
  m.timeline.push(e);
  newTimeline.push(e);
  if (m.timeline.length > TIMELINE_ROWS) m.timeline.splice(0, m.timeline.length - TIMELINE_ROWS);
}

// ------------------------------------------------------------------ rendering

function scheduleRender() {
  if (renderQueued) return;
  renderQueued = true;
  setTimeout(() => { renderQueued = false; render(); }, RENDER_EVERY_MS);
}

function text(tag, cls, content) {
  const el = document.createElement(tag);
  if (cls) el.className = cls;
  if (content !== undefined) el.textContent = content;
  return el;
}

function condText(c) {
  if (!c) return '';
  const parts = [];
  for (const [k, label] of [['initial', 'initial'], ['during', 'during'], ['final', 'final'], ['on', 'turn_on'], ['off', 'turn_off']]) {
    if (c[k]) parts.push(label + ': ' + c[k]);
  }
  return parts.join('; ');
}

function fillRow(row, n) {
  row.className = 'row st-' + n.state + (n.inserted ? ' instance' : '');
  row.querySelector('.state').textContent = n.state;
  row.querySelector('.reason').textContent = n.state === 'failed' ? n.reason : '';
  row.querySelector('.note').textContent = n.note;
}

function makeRow(n) {
  const row = text('div');
  row.dataset.path = n.path;
  row.dataset.id = n.id;
  row.style.paddingLeft = (6 + n.depth * 16) + 'px';
  const toggle = text('span', 'toggle', n.children.length ? (n.expanded ? '▾' : '▸') : '');
  row.append(toggle, text('span', 'kind', n.kind || 'node'), text('span', 'name', n.name),
    text('span', 'state'), text('span', 'reason'));
  if (n.inserted) {
    row.append(text('span', 'inserted',
      `⟳ inserted by the ${n.inserted.step} step (${n.inserted.strategy}) for ${n.inserted.goals.join(', ')} at ${n.inserted.t.toFixed(2)} s`));
    row.querySelector('.inserted').dataset.step = n.inserted.step;
  }
  row.append(text('span', 'note'));
  const cond = condText(n.cond);
  if (cond) row.append(text('span', 'cond', cond));
  fillRow(row, n);
  n.el = row;
  return row;
}

function renderTree() {
  const tree = $('tree');
  const rows = [];
  for (const n of model.nodes) n.el = null;
  if (!model.nodes.length) { tree.replaceChildren(); return; }
  const stack = [[0, null]];
  while (stack.length && rows.length < MAX_ROWS) {
    const [id, more] = stack.pop();
    if (more) { rows.push(more); continue; }
    const n = model.nodes[id];
    rows.push(makeRow(n));
    if (!n.expanded) continue;
    const shown = n.children.slice(0, n.shown);
    if (n.children.length > n.shown) {
      const line = text('div', 'more', `… ${n.children.length - n.shown} more under ${n.name}`);
      line.style.paddingLeft = (22 + (n.depth + 1) * 16) + 'px';
      line.dataset.more = n.id;
      stack.push([0, line]);
    }
    for (let i = shown.length - 1; i >= 0; i--) stack.push([shown[i], null]);
  }
  if (stack.length) rows.push(text('div', 'more', 'the rest of the tree is not drawn: collapse or search'));
  tree.replaceChildren(...rows);
}

function renderFlags() {
  const body = $('flags').tBodies[0];
  for (const name of model.flagOrder) {
    let row = body.querySelector(`tr[data-flag="${CSS.escape(name)}"]`);
    if (!row) {
      row = text('tr');
      row.dataset.flag = name;
      row.append(text('td', 'name', name), text('td', 'value'), text('td', 'by'), text('td', 'at'));
      body.append(row);
    }
    const f = model.flags.get(name);
    const value = row.querySelector('.value');
    value.textContent = f.value ? 'true' : 'false';
    value.className = 'value ' + (f.value ? 'on' : 'off');
    row.querySelector('.by').textContent = f.by || (f.sensor ? 'sensor' : 'initial');
    row.querySelector('.at').textContent = f.t === null ? '' : f.t.toFixed(2) + ' s';
    row.classList.toggle('changed', changedFlags.has(name));
  }
}

function eventLine(e) {
  switch (e.event) {
    case 'start': return '▸ ' + e.node;
    case 'success': return '✓ ' + e.node;
    case 'skip': return '↷ ' + e.node + ' (final already holds)';
    case 'failure': return '✗ ' + e.node + ' (' + e.reason + ')';
    case 'replan': return `⟳ planner inserts ${e.macro} under ${e.node} for ${e.goals.join(', ')} [${e.step} step, ${e.strategy}]`;
    case 'replan_failed': return `⟳ planner has nothing for ${e.goals.join(', ')} at ${e.node} (${e.why})`;
    case 'flag': return `${e.flag} = ${e.value} (by ${e.by})`;
    case 'mission': return `mission ${e.outcome === 'success' ? 'succeeded' : 'failed'}, ${e.replans} replans${e.reason ? ' (' + e.reason + ')' : ''}`;
  }
  return e.event;
}

function timelineItem(e) {
  const li = text('li', e.event);
  li.append(text('span', 't', e.t.toFixed(2) + ' s'), document.createTextNode(eventLine(e)));
  return li;
}

function renderTimeline(full) {
  const list = $('timeline');
  if (full) {
    list.replaceChildren(...model.timeline.slice().reverse().map(timelineItem));
  } else if (newTimeline.length) {
    const items = newTimeline.slice(-TIMELINE_ROWS).reverse().map(timelineItem);
    list.prepend(...items);
    while (list.childElementCount > TIMELINE_ROWS) list.lastElementChild.remove();
  }
  newTimeline = [];
}

function renderMap() {
  const map = structure.map;
  if (!map) return;
  $('map-panel').hidden = false;
  const canvas = $('map');
  const g = canvas.getContext('2d');
  const [x0, y0, x1, y1] = map.bounds;
  const margin = 10;
  const scale = Math.min((canvas.width - 2 * margin) / (x1 - x0), (canvas.height - 2 * margin) / (y1 - y0));
  const X = (x) => margin + (x - x0) * scale;
  const Y = (y) => canvas.height - margin - (y - y0) * scale;
  g.clearRect(0, 0, canvas.width, canvas.height);
  g.save();
  g.beginPath();  // long echoes end at the map's edge
  g.rect(X(x0), Y(y1), (x1 - x0) * scale, (y1 - y0) * scale);
  g.clip();
  g.font = '10px sans-serif';
  g.setLineDash([4, 3]);
  g.strokeStyle = '#b0bec5';
  for (const a of map.areas) {
    g.strokeRect(X(a.rect[0]), Y(a.rect[3]), (a.rect[2] - a.rect[0]) * scale, (a.rect[3] - a.rect[1]) * scale);
  }
  g.setLineDash([]);
  for (const b of map.blocks) {
    g.fillStyle = map.styles[b.style] ? map.styles[b.style].colour : '#888';
    g.fillRect(X(b.rect[0]), Y(b.rect[3]), (b.rect[2] - b.rect[0]) * scale, (b.rect[3] - b.rect[1]) * scale);
  }
  g.lineWidth = 2;
  for (const l of map.lines) {
    g.strokeStyle = map.styles[l.style] ? map.styles[l.style].colour : '#333';
    g.beginPath(); g.moveTo(X(l.a[0]), Y(l.a[1])); g.lineTo(X(l.b[0]), Y(l.b[1])); g.stroke();
  }
  g.fillStyle = '#37474f';
  for (const p of map.places) {
    g.beginPath(); g.arc(X(p.at[0]), Y(p.at[1]), p.start ? 4 : 2.5, 0, 2 * Math.PI); g.fill();
    g.fillText(p.name, X(p.at[0]) + 4, Y(p.at[1]) - 4);
  }
  g.lineWidth = 1;
  for (const e of model.echoes) {
    g.strokeStyle = e[5] ? 'rgba(120,144,156,.35)' : (e[4] ? 'rgba(239,108,0,.6)' : 'rgba(198,40,40,.6)');
    g.beginPath(); g.moveTo(X(e[0]), Y(e[1])); g.lineTo(X(e[2]), Y(e[3])); g.stroke();
  }
  if (model.path.length) {
    g.strokeStyle = '#1565c0';
    g.lineWidth = 2;
    g.beginPath();
    model.path.forEach((p, i) => (i ? g.lineTo(X(p[1]), Y(p[2])) : g.moveTo(X(p[1]), Y(p[2]))));
    g.stroke();
  }
  if (model.at) {
    g.fillStyle = '#0d47a1';
    g.beginPath(); g.arc(X(model.at[0]), Y(model.at[1]), 5, 0, 2 * Math.PI); g.fill();
  }
  g.restore();
  canvas.dataset.pathPoints = model.path.length;
  canvas.dataset.echoes = model.echoes.length;
}

function renderStatus() {
  let state = structure.mode === 'replay' ? 'replay' : ended ? 'ended' : paused ? 'paused' : 'live';
  let label = state;
  if (model.mission) {
    label = (state === 'replay' ? 'replay: ' : '') + 'mission ' + (model.mission.outcome === 'success' ? 'succeeded' : 'failed') +
      (model.mission.reason ? ' (' + model.mission.reason + ')' : '');
  }
  if (state === 'ended' && !model.mission) label = 'ended';
  document.body.dataset.state = state;
  document.body.dataset.seq = lastSeq;
  $('status').textContent = label;
  $('clock').textContent = (model.t / 1000).toFixed(2) + ' s';
  $('pause').textContent = paused ? 'Resume' : 'Pause';
  for (const id of ['pause', 'step', 'stop']) $(id).disabled = ended;
}

function render(full) {
  if (treeDirty || full) {
    renderTree();
    treeDirty = false;
    if ($('follow').checked && structure.mode === 'live') {
      const running = [...$('tree').querySelectorAll('.row.st-running')].pop();
      if (running) running.scrollIntoView({ block: 'nearest' });
    }
  } else {
    for (const id of dirtyRows) {
      const n = model.nodes[id];
      if (n && n.el) fillRow(n.el, n);
    }
  }
  dirtyRows.clear();
  renderFlags();
  changedFlags = new Set();
  renderTimeline(full);
  renderMap();
  renderStatus();
}

// ------------------------------------------------------------------ interaction

$('tree').addEventListener('click', (ev) => {
  const more = ev.target.closest('.more');
  if (more && more.dataset.more) {
    model.nodes[+more.dataset.more].shown += CHILD_PAGE;
    treeDirty = true; render();
    return;
  }
  const row = ev.target.closest('.row');
  if (!row || !ev.target.classList.contains('toggle')) return;
  const n = model.nodes[+row.dataset.id];
  n.expanded = !n.expanded;
  treeDirty = true; render();
});

$('collapse').addEventListener('click', () => {
  for (const n of model.nodes) n.expanded = n.depth < 1;
  $('follow').checked = false;
  treeDirty = true; render();
});

// Opens the tree down to node `id`, past any "more" line on the way.
function reveal(id) {
  const n = model.nodes[id];
  for (let child = id, p = n.parent; p >= 0; child = p, p = model.nodes[p].parent) {
    const parent = model.nodes[p];
    parent.expanded = true;
    const at = parent.children.indexOf(child);
    if (at >= parent.shown) parent.shown = at + 1;
  }
  treeDirty = true;
  render();
  if (n.el) { n.el.classList.add('found'); n.el.scrollIntoView({ block: 'center' }); }
}

let searchTimer = 0;
$('search').addEventListener('input', () => {
  clearTimeout(searchTimer);
  searchTimer = setTimeout(() => {
    const q = $('search').value.trim().toLowerCase();
    const results = $('results');
    results.replaceChildren();
    results.hidden = !q;
    if (!q) return;
    let count = 0;
    for (const n of model.nodes) {
      if (!n.path.toLowerCase().includes(q)) continue;
      if (++count > 100) { results.append(text('li', '', '… more: say more')); break; }
      const li = text('li', '', n.path + ' (' + n.state + ')');
      li.dataset.id = n.id;
      results.append(li);
    }
    if (!count) results.append(text('li', '', 'no node matches'));
  }, 150);
});
$('results').addEventListener('click', (ev) => {
  const li = ev.target.closest('li');
  if (li && li.dataset.id) { $('follow').checked = false; reveal(+li.dataset.id); }
});

async function control(action) {
  const answer = await fetch('api/control?do=' + action, { method: 'POST' });
  if (!answer.ok) $('status').textContent = (await answer.text()).trim();
}
$('pause').addEventListener('click', () => control(paused ? 'resume' : 'pause'));
$('step').addEventListener('click', () => control('step'));
$('stop').addEventListener('click', () => control('stop'));

// ------------------------------------------------------------------ live

function applySnapshot(s) {
  model = newModel();
  for (const r of s.replans) insertMacro(model, r);
  for (const [path, [state, reason]] of Object.entries(s.nodes)) {
    const n = nodeAt(model, path);
    n.state = state; n.reason = reason;
    if (state === 'running') follow(model, n);
  }
  for (const [name, value, by, t] of s.flags) {
    const old = model.flags.get(name);
    if (!old) model.flagOrder.push(name);
    model.flags.set(name, { value, by, t: by ? t / 1000 : null, sensor: old ? old.sensor : false });
  }
  model.timeline = s.timeline;
  model.mission = s.mission;
  model.t = s.t;
  model.path = s.path;
  model.echoes = s.echoes;
  if (s.path.length) { const last = s.path[s.path.length - 1]; model.at = [last[1], last[2]]; }
  lastSeq = s.seq;
  paused = s.paused;
  treeDirty = true;
  render(true);
}

function applyBatch(b) {
  lastSeq = b.seq;
  paused = b.paused;
  for (const e of b.events) apply(model, e, true);
  model.t = Math.max(model.t, b.t);
  if (b.robot) {
    for (const p of b.robot.path) model.path.push(p);
    if (model.path.length > 8000) model.path = model.path.filter((_, i) => i % 2 === 0);
    model.at = b.robot.at;
    if (b.robot.echoes) model.echoes = b.robot.echoes;
  }
  scheduleRender();
}

function live() {
  const stream = new EventSource('api/events');
  stream.addEventListener('snapshot', (m) => applySnapshot(JSON.parse(m.data)));
  stream.addEventListener('batch', (m) => applyBatch(JSON.parse(m.data)));
  stream.addEventListener('control', (m) => { paused = JSON.parse(m.data).paused; scheduleRender(); });
  stream.addEventListener('end', () => { ended = true; stream.close(); render(); });
  stream.onerror = () => {
    if (ended) return;
    if (model && model.mission) { ended = true; stream.close(); render(); return; }
    $('status').textContent = 'reconnecting';
  };
}

// ------------------------------------------------------------------ replay

let replayEvents = [];
let replayAt = 0;  // events applied
let playTimer = 0;

function replayTo(ms) {
  if (replayAt > 0 && ms < Math.round(replayEvents[replayAt - 1].t * 1000)) {
    model = newModel();
    replayAt = 0;
    treeDirty = true;
  }
  while (replayAt < replayEvents.length && Math.round(replayEvents[replayAt].t * 1000) <= ms) {
    apply(model, replayEvents[replayAt++], true);
  }
  model.t = ms;
  document.body.dataset.applied = replayAt;
  render(true);
}

async function replay() {
  replayEvents = await (await fetch('api/replay')).json();
  const slider = $('slider');
  const end = replayEvents.length ? Math.round(replayEvents[replayEvents.length - 1].t * 1000) : 0;
  slider.max = end;
  slider.step = 1;
  slider.value = 0;
  $('replay').hidden = false;
  slider.addEventListener('input', () => replayTo(+slider.value));
  $('play').addEventListener('click', () => {
    if (playTimer) { clearInterval(playTimer); playTimer = 0; $('play').textContent = 'Play'; return; }
    $('play').textContent = 'Pause';
    playTimer = setInterval(() => {
      const next = replayEvents.find((e) => Math.round(e.t * 1000) > +slider.value);
      if (!next) { clearInterval(playTimer); playTimer = 0; $('play').textContent = 'Play'; return; }
      slider.value = Math.round(next.t * 1000);
      replayTo(+slider.value);
    }, 200);
  });
  replayTo(0);
  document.body.dataset.replayReady = 'yes';
}

// ------------------------------------------------------------------ start

(async function main() {
  structure = await (await fetch('api/structure')).json();
  $('title').textContent = structure.title;
  $('controls').hidden = !structure.control;
  model = newModel();
  render(true);
  if (structure.mode === 'replay') replay(); else live();
})();
