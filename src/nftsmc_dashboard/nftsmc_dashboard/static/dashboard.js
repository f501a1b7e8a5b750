// The dashboard page: live plots (uPlot) and one form per node, over one websocket.
// The server sends hello, samples, parameters, changed, status, diagnostics, lifecycle and
// result messages (nftsmc_dashboard/model.py); the page sends {"type": "set", ...},
// {"type": "transition", ...} and {"type": "setpoint", ...} requests.
'use strict';

(function () {
  const SIGNALS = ['t', 'x1', 'x2', 'x3', 'u', 'd', 'd_hat_f', 's', 'sigma', 'r'];
  const COL = Object.fromEntries(SIGNALS.map((name, i) => [name, i]));
  const PLOTS = [
    {id: 'plot-states', title: 'state (r: what x1 tracks)', series: [['x1', '#1f77b4'], ['x2', '#ff7f0e'], ['x3', '#2ca02c'], ['r', '#000000', [6, 4]]]},
    {id: 'plot-control', title: 'control u', series: [['u', '#d62728']]},
    {id: 'plot-disturbance', title: 'disturbance: true d and estimate d\u0302_f', series: [['d', '#7f7f7f'], ['d_hat_f', '#9467bd']]},
    {id: 'plot-surfaces', title: 'surfaces s and \u03c3', series: [['s', '#17becf'], ['sigma', '#8c564b']]},
  ];
  const LABELS = {d_hat_f: 'd\u0302_f', sigma: '\u03c3'};

  const state = {
    ws: null, nextId: 1, windowS: 10,
    columns: SIGNALS.map(() => []),   // rolling window, one array per signal
    runs: 0, dirty: false, runStart: null,   // runStart: [t, x1, x2, x3] of the run's first row
    nodes: {},                        // node -> {form, params: {name: info}}
    pending: {},                      // request id -> {node, names}
  };
  const plotsSection = document.getElementById('plots');
  const controls = document.getElementById('controls');
  const applyButton = document.getElementById('apply-together');
  const stagedCount = document.getElementById('staged-count');

  // --- plots ------------------------------------------------------------------------
  function plotWidth(element) { return Math.max(300, element.clientWidth - 10); }
  // two rows of plots fill the window below the header (legend and title included)
  function plotHeight() { return Math.max(180, Math.floor((window.innerHeight - 110) / 2) - 75); }

  const charts = PLOTS.map((plot) => {
    const element = document.getElementById(plot.id);
    const options = {
      title: plot.title, width: plotWidth(element), height: plotHeight(),
      scales: {x: {time: false}},
      axes: [{label: 't [s]'}, {}],
      series: [{label: 't', value: (u, v) => v == null ? '-' : v.toFixed(3)}].concat(plot.series.map(([name, color, dash]) => ({
        label: LABELS[name] || name, stroke: color, width: 1.5, spanGaps: false, dash,
        value: (u, v) => v == null ? '-' : v.toPrecision(4),
      }))),
      legend: {live: true},
      cursor: {drag: {x: false, y: false}},
    };
    return {plot, element, chart: new uPlot(options, [[], ...plot.series.map(() => [])], element)};
  });

  window.addEventListener('resize', () => {
    for (const {element, chart} of charts) chart.setSize({width: plotWidth(element), height: plotHeight()});
  });

  function clearPlots() {
    state.columns = SIGNALS.map(() => []);
    state.runs += 1;
    state.runStart = null;
    state.dirty = true;
  }

  function addRows(rows) {
    const columns = state.columns;
    // the run's first row as this page got it: kept when the window moves past it
    if (state.runStart === null && rows.length) state.runStart = rows[0].slice(0, 4);
    for (const row of rows) {
      for (let i = 0; i < SIGNALS.length; i++) columns[i].push(row[i]);
    }
    trimWindow();
    state.dirty = true;
  }

  function trimWindow() {
    const t = state.columns[0];
    if (!t.length) return;
    const oldest = t[t.length - 1] - state.windowS;
    let cut = 0;
    while (cut < t.length && t[cut] < oldest) cut++;
    if (cut) for (const column of state.columns) column.splice(0, cut);
  }

  function redraw() {
    if (state.dirty) {
      state.dirty = false;
      const t = state.columns[0];
      for (const {plot, chart} of charts) {
        chart.setData([t, ...plot.series.map(([name]) => state.columns[COL[name]])]);
      }
      plotsSection.dataset.rows = String(t.length);
      plotsSection.dataset.firstT = t.length ? String(t[0]) : '';
      plotsSection.dataset.lastT = t.length ? String(t[t.length - 1]) : '';
      const r = state.columns[COL.r];
      plotsSection.dataset.lastR = r.length && r[r.length - 1] != null ? String(r[r.length - 1]) : '';
      plotsSection.dataset.runs = String(state.runs);
      plotsSection.dataset.firstX = t.length ? JSON.stringify(
        ['x1', 'x2', 'x3'].map((name) => state.columns[COL[name]][0])) : '';
      plotsSection.dataset.runFirstT = state.runStart ? String(state.runStart[0]) : '';
      plotsSection.dataset.runFirstX = state.runStart ? JSON.stringify(state.runStart.slice(1))
        : '';
    }
    requestAnimationFrame(redraw);
  }
  requestAnimationFrame(redraw);

  const windowInput = document.getElementById('window');
  windowInput.addEventListener('change', () => {
    const value = Number(windowInput.value);
    if (Number.isFinite(value) && value >= 0.5 && value <= 600) {
      state.windowS = value;
      trimWindow();
      state.dirty = true;
    } else {
      windowInput.value = String(state.windowS);
    }
  });

  // --- forms ------------------------------------------------------------------------
  function formatValue(info, value) {
    if (value === null || value === undefined) return '';
    if (info.type === 'double_array') return value.join(', ');
    return String(value);
  }

  // The value a field holds as the node's type, or an Error saying why not.
  function fieldValue(info, input) {
    const text = input.value.trim();
    switch (info.type) {
      case 'double': case 'integer': {
        const number = text === '' ? NaN : Number(text);
        if (!Number.isFinite(number)) return new Error(`${info.name} needs a number`);
        if (info.type === 'integer' && !Number.isInteger(number)) return new Error(`${info.name} needs an integer`);
        return number;
      }
      case 'bool': return text === 'true';
      case 'double_array': {
        const items = text.replace(/^\[|\]$/g, '').split(',').map((s) => s.trim()).filter((s) => s !== '');
        const numbers = items.map(Number);
        if (!numbers.length || !numbers.every(Number.isFinite)) return new Error(`${info.name} needs numbers separated by commas`);
        return numbers;
      }
      default: return input.value;
    }
  }

  function makeInput(node, info) {
    let input;
    if (info.type === 'bool' || info.choices.length) {
      input = document.createElement('select');
      for (const choice of (info.type === 'bool' ? ['true', 'false'] : info.choices)) {
        const option = document.createElement('option');
        option.value = option.textContent = choice;
        input.appendChild(option);
      }
      input.addEventListener('change', () => send(node, [info.name], false));
    } else {
      input = document.createElement('input');
      if (info.type === 'double' || info.type === 'integer') {
        input.type = 'number';
        input.step = info.type === 'integer' ? '1' : 'any';
        if (info.min !== null) input.min = String(info.min);
        if (info.max !== null) input.max = String(info.max);
      } else {
        input.type = 'text';
      }
      input.addEventListener('input', () => markStaged(node, info.name));
      input.addEventListener('keydown', (event) => {
        if (event.key === 'Enter') { event.preventDefault(); send(node, [info.name], false); }
        if (event.key === 'Escape') { resetField(node, info.name); }
      });
    }
    input.name = info.name;
    input.id = `${node}-${info.name}`;
    input.title = [info.description, info.constraints].filter(Boolean).join('\n');
    input.disabled = info.read_only;
    input.value = formatValue(info, info.value);
    return input;
  }

  function buildForm(node, parameters, available) {
    let entry = state.nodes[node];
    if (!entry) {
      const form = document.createElement('form');
      form.dataset.node = node;
      form.setAttribute('autocomplete', 'off');
      form.addEventListener('submit', (event) => event.preventDefault());
      controls.appendChild(form);
      entry = state.nodes[node] = {form, params: {}};
    }
    const form = entry.form;
    // the same node described again (it re-announced its parameters): the same fields, their
    // values updated in place, so what the user is typing and the elements stay
    const signature = JSON.stringify(parameters.map((p) => [p.name, p.type, p.read_only]));
    if (available && form.dataset.available === 'true' && entry.signature === signature) {
      onChanged({node, values: Object.fromEntries(parameters.map((p) => [p.name, p.value]))});
      return;
    }
    entry.signature = signature;
    form.dataset.available = String(available);
    form.replaceChildren();
    const heading = document.createElement('h2');
    heading.textContent = node;
    form.appendChild(heading);
    const alert = document.createElement('p');
    alert.className = 'alert';
    alert.setAttribute('role', 'alert');
    form.appendChild(alert);
    entry.alert = alert;
    entry.params = {};
    const fixed = document.createElement('details');
    const summary = document.createElement('summary');
    summary.textContent = 'read-only (set at start)';
    fixed.appendChild(summary);
    const ordered = parameters.filter((p) => p.name === 'x0').concat(parameters.filter((p) => p.name !== 'x0'));
    for (const info of ordered) {
      entry.params[info.name] = info;
      const row = document.createElement('div');
      row.className = 'field';
      const label = document.createElement('label');
      label.htmlFor = `${node}-${info.name}`;
      label.textContent = info.name;
      label.title = info.description;
      row.appendChild(label);
      row.appendChild(makeInput(node, info));
      (info.read_only ? fixed : form).appendChild(row);
      if (info.name === 'x0' && !info.read_only) {
        const button = document.createElement('button');
        button.type = 'button';
        button.id = 'new-run';
        button.textContent = 'New run from x0';
        button.title = 'set x0 (the value in the field): the plant starts a new run from it';
        button.addEventListener('click', () => send(node, ['x0'], false));
        const holder = document.createElement('div');
        holder.className = 'field';
        holder.appendChild(document.createElement('span'));
        holder.appendChild(button);
        form.appendChild(holder);
      }
    }
    if (fixed.children.length > 1) form.appendChild(fixed);
    updateStaged();
  }

  function field(node, name) {
    const entry = state.nodes[node];
    return entry ? entry.form.querySelector(`[name="${CSS.escape(name)}"]`) : null;
  }

  function markStaged(node, name) {
    const input = field(node, name);
    const info = state.nodes[node].params[name];
    input.classList.toggle('staged', input.value !== formatValue(info, info.value));
    updateStaged();
  }

  function stagedFields() {
    return [...controls.querySelectorAll('form .staged')];
  }

  function updateStaged() {
    const count = stagedFields().length;
    applyButton.disabled = count === 0;
    stagedCount.textContent = count ? `${count} edited` : '';
  }

  function resetField(node, name) {
    const input = field(node, name);
    const info = state.nodes[node] && state.nodes[node].params[name];
    if (!input || !info) return;
    input.value = formatValue(info, info.value);
    input.classList.remove('staged', 'sent');
    updateStaged();
  }

  function showAlert(node, text) {
    const entry = state.nodes[node];
    if (entry) entry.alert.textContent = text;
  }

  // Send the fields ``names`` of ``node`` (one request; atomic: all or none).
  function send(node, names, atomic) {
    const entry = state.nodes[node];
    const values = {};
    for (const name of names) {
      const value = fieldValue(entry.params[name], field(node, name));
      if (value instanceof Error) {      // never sent: the page's own check
        showAlert(node, value.message);
        resetField(node, name);
        return;
      }
      values[name] = value;
    }
    if (!state.ws || state.ws.readyState !== WebSocket.OPEN) {
      showAlert(node, 'not connected to the dashboard server');
      return;
    }
    const id = state.nextId++;
    state.pending[id] = {node, names};
    for (const name of names) {
      const input = field(node, name);
      input.classList.remove('staged');
      input.classList.add('sent');
    }
    updateStaged();
    state.ws.send(JSON.stringify({type: 'set', id, node, values, atomic}));
  }

  applyButton.addEventListener('click', () => {
    const byNode = {};
    for (const input of stagedFields()) {
      const node = input.closest('form').dataset.node;
      (byNode[node] = byNode[node] || []).push(input.name);
    }
    for (const [node, names] of Object.entries(byNode)) send(node, names, true);
  });

  function onResult(message) {
    const request = state.pending[message.id] || {node: message.node, names: message.names};
    delete state.pending[message.id];
    if (!request.node) return;
    if (message.ok) {
      showAlert(request.node, '');
      for (const name of request.names) {
        const input = field(request.node, name);
        if (input) input.classList.remove('sent');
      }
    } else {
      showAlert(request.node, `${request.node} refused: ${message.reason}`);
      for (const name of request.names) resetField(request.node, name);
      if (request.transition) document.getElementById('controller-switch').disabled = false;
    }
  }

  function onChanged(message) {
    const entry = state.nodes[message.node];
    if (!entry) return;
    for (const [name, value] of Object.entries(message.values)) {
      const info = entry.params[name];
      if (!info) continue;
      info.value = value;
      const input = field(message.node, name);
      // a field being edited keeps what the user typed; the others show the node's value
      if (input && !input.classList.contains('staged') && document.activeElement !== input) {
        input.value = formatValue(info, value);
        input.classList.remove('sent');
      } else if (input && input.classList.contains('sent')) {
        input.value = formatValue(info, value);
        input.classList.remove('sent');
      }
    }
  }

  function onStatus(status) {
    const badge = document.getElementById('plant-status');
    badge.dataset.state = status.state;
    badge.textContent = `plant: ${status.state}${status.reason ? ' (' + status.reason + ')' : ''}`;
  }

  // the badge `${group}-${node}` in the header span `group`, made the first time
  function nodeBadge(group, node) {
    let badge = document.getElementById(`${group}-${node}`);
    if (!badge) {
      badge = document.createElement('span');
      badge.id = `${group}-${node}`;
      badge.className = 'badge';
      document.getElementById(group).appendChild(badge);
    }
    return badge;
  }

  // each loop node's last /diagnostics report: a badge with its level, the message as its title
  function onDiagnostics(message) {
    const badge = nodeBadge('health', message.node);
    badge.dataset.level = message.level;
    badge.textContent = `${message.node}: ${message.level}`;
    badge.title = message.message;
  }

  // each loop node's lifecycle state (a managed node); the controller's can be switched here
  function onLifecycle(message) {
    const badge = nodeBadge('lifecycle', message.node);
    badge.dataset.lifecycle = message.state;
    badge.textContent = `${message.node}: ${message.state}`;
    if (message.node === 'controller') {
      const button = document.getElementById('controller-switch');
      button.disabled = !['active', 'inactive'].includes(message.state);
      button.dataset.transition = message.state === 'active' ? 'deactivate' : 'activate';
      button.textContent = message.state === 'active' ? 'Deactivate controller'
        : 'Activate controller';
    }
  }

  // a setpoint for x1 on the controller's reference topic (it tracks it with reference: topic)
  const setpointInput = document.getElementById('setpoint');
  setpointInput.addEventListener('keydown', (event) => {
    if (event.key !== 'Enter') return;
    event.preventDefault();
    const value = Number(setpointInput.value);
    if (setpointInput.value.trim() === '' || !Number.isFinite(value)) {
      showAlert('controller', 'a setpoint is a finite number');
      return;
    }
    if (!state.ws || state.ws.readyState !== WebSocket.OPEN) {
      showAlert('controller', 'not connected to the dashboard server');
      return;
    }
    const id = state.nextId++;
    state.pending[id] = {node: 'controller', names: []};
    state.ws.send(JSON.stringify({type: 'setpoint', id, value}));
  });

  document.getElementById('controller-switch').addEventListener('click', (event) => {
    const transition = event.target.dataset.transition;
    if (!transition || !state.ws || state.ws.readyState !== WebSocket.OPEN) return;
    const id = state.nextId++;
    state.pending[id] = {node: 'controller', names: [], transition};
    event.target.disabled = true;          // until the node says what it is now
    state.ws.send(JSON.stringify({type: 'transition', id, node: 'controller', transition}));
  });

  // --- the websocket ------------------------------------------------------------------
  function connect() {
    const badge = document.getElementById('connection');
    const ws = new WebSocket(`${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws`);
    state.ws = ws;
    ws.addEventListener('open', () => { badge.dataset.state = 'open'; badge.textContent = 'connected'; });
    ws.addEventListener('close', () => {
      badge.dataset.state = 'closed';
      badge.textContent = 'disconnected: retrying';
      setTimeout(connect, 1000);
    });
    ws.addEventListener('message', (event) => {
      const message = JSON.parse(event.data);
      switch (message.type) {
        case 'hello':
          state.windowS = message.window;
          windowInput.value = String(message.window);
          break;
        case 'samples':
          if (message.new_run) clearPlots();
          addRows(message.rows);
          break;
        case 'parameters': buildForm(message.node, message.parameters, message.available); break;
        case 'changed': onChanged(message); break;
        case 'status': onStatus(message.status); break;
        case 'diagnostics': onDiagnostics(message); break;
        case 'lifecycle': onLifecycle(message); break;
        case 'result': onResult(message); break;
      }
    });
  }
  connect();
})();
