// Runs compared on one map: each run's trajectory in its colour over an
// occupancy grid, the ground truth and the landmarks; a metrics table and
// the options that differ.
import {getJson, errorText} from './api.js';
import {h, mount, errorBox, fmt, table, go} from './ui.js';
import {buildingMap, authTileLayer, landmarkLayer, polyline, geoJsonLayer,
        legendControl, fitTo, PALETTE, leaflet} from './map.js';

// Numeric leaves of a metrics object: [["ate_map.rmse", 0.31], ...].
function leaves(obj, prefix = '', out = []) {
  if (obj && typeof obj === 'object' && !Array.isArray(obj)) {
    for (const [k, v] of Object.entries(obj)) leaves(v, prefix ? `${prefix}.${k}` : k, out);
  } else if (typeof obj === 'number' || typeof obj === 'string') {
    out.push([prefix, obj]);
  }
  return out;
}

const METRIC_ORDER = ['ate_map.rmse', 'ate_map.mean', 'ate_map.median', 'ate_map.max',
                      'ate_map.final_position_error_m', 'ate_map.final_heading_error_deg',
                      'ate_building.rmse', 'ate_building.max', 'rpe_1m.translation_m.rmse',
                      'rpe_1m.rotation_deg.rmse'];

function metricRank(path) {
  const i = METRIC_ORDER.indexOf(path);
  if (i >= 0) return i;
  if (path.startsWith('qr')) return 100;
  return 200;
}

async function pickSurvey(signal) {
  let list;
  try {
    list = await getJson('/api/v1/surveys?limit=200', {signal});
  } catch (e) {
    return mount(h('h1', {}, 'Compare runs'), errorBox(e, 'list the surveys'));
  }
  if (!list.surveys.length) {
    return mount(h('h1', {}, 'Compare runs'), h('p', {class: 'empty'}, 'No surveys yet.'));
  }
  mount(h('h1', {}, 'Compare runs'), h('p', {}, 'Pick the survey whose runs to compare:'),
        h('ul', {class: 'plain'}, list.surveys.map((s) =>
          h('li', {}, h('a', {href: `#/compare?survey=${encodeURIComponent(s.id)}`}, s.id),
            ` (${s.building}, ${fmt(s.duration_s, 0)} s)`))));
}

export async function comparePage(params, signal, onLeave) {
  const surveyId = params.get('survey');
  if (!surveyId) return pickSurvey(signal);
  mount(h('h1', {}, `Compare runs of ${surveyId}`), h('p', {class: 'muted'}, 'Loading…'));
  let survey, runList;
  try {
    [survey, runList] = await Promise.all([
      getJson(`/api/v1/surveys/${encodeURIComponent(surveyId)}`, {signal}),
      getJson(`/api/v1/surveys/${encodeURIComponent(surveyId)}/runs?limit=200`, {signal}),
    ]);
  } catch (e) {
    return mount(h('h1', {}, `Compare runs of ${surveyId}`), errorBox(e, 'load the runs'));
  }
  const done = runList.runs.filter((r) => r.state === 'done');
  let selected = (params.get('runs') || '').split(',').filter(Boolean).map(Number);
  if (!selected.length) selected = done.slice(-4).map((r) => r.id);
  selected = selected.filter((id) => done.some((r) => r.id === id));

  const picker = h('fieldset', {class: 'run-picker'}, h('legend', {}, 'Runs'),
    done.length ? done.map((r) => h('label', {},
      h('input', {type: 'checkbox', value: r.id, checked: selected.includes(r.id),
                  onchange: () => {
                    const ids = [...picker.querySelectorAll('input:checked')].map((x) => x.value);
                    go(`#/compare?survey=${encodeURIComponent(surveyId)}&runs=${ids.join(',')}`);
                  }}),
      ` #${r.id} ${r.variant}`)) : h('p', {class: 'empty'}, 'No finished runs yet.'),
    h('a', {class: 'button', href: `#/runs/new?survey=${encodeURIComponent(surveyId)}`},
      'Start a run'));
  const mapDiv = h('div', {class: 'map', id: 'compare-map'});
  const status = h('div', {class: 'map-status', id: 'map-status', 'aria-live': 'polite'});
  const metricsBox = h('section', {class: 'card', id: 'metrics'}, h('h2', {}, 'Metrics'),
                       h('p', {class: 'muted'}, 'Loading…'));
  const optionsBox = h('section', {class: 'card', id: 'options'}, h('h2', {}, 'Options'));
  mount(h('h1', {}, `Compare runs of `, h('a', {href: `#/surveys/${encodeURIComponent(surveyId)}`},
          surveyId)),
        h('div', {class: 'split'},
          h('div', {class: 'map-col'}, mapDiv, status),
          h('aside', {class: 'side'}, picker, h('div', {id: 'run-legend'}))),
        metricsBox, optionsBox);

  const L = leaflet();
  const map = buildingMap(mapDiv);
  onLeave(() => { map.stop(); map.remove(); });
  const errors = [];
  const note = (text) => {
    errors.push(text);
    status.replaceChildren(...errors.map((t) => h('div', {class: 'error-text'}, t)));
  };

  let runs = [];
  try {
    runs = await Promise.all(selected.map((id) => getJson(`/api/v1/runs/${id}`, {signal})));
  } catch (e) {
    metricsBox.replaceChildren(h('h2', {}, 'Metrics'), errorBox(e, 'load the runs'));
    return;
  }
  const colour = (i) => PALETTE[i % PALETTE.length];
  const overlays = {};
  const fitLayers = [];

  // The occupancy grid: the chosen run's, or the first selected one with one.
  const withGrid = runs.filter((r) => (r.artifacts || []).some((a) => a.name === 'map.pgm'));
  const gridRun = withGrid.find((r) => String(r.id) === params.get('grid')) || withGrid[0];
  let tilesLoaded = 0;
  if (gridRun) {
    const grid = authTileLayer(`/api/v1/runs/${gridRun.id}/tiles/{z}/{x}/{y}.png`, {},
      (e) => note(`occupancy tiles of run ${gridRun.id}: ${errorText(e)}`));
    grid.on('tileload', () => { tilesLoaded += 1; mapDiv.dataset.tilesLoaded = tilesLoaded; });
    grid.addTo(map);
    overlays[`occupancy grid of run #${gridRun.id}`] = grid;
  }

  if (survey.has_groundtruth) {
    try {
      const gt = await getJson(`/api/v1/surveys/${encodeURIComponent(surveyId)}/groundtruth?format=json`,
                               {signal});
      const line = polyline(gt.poses.map((p) => [p[1], p[2]]),
                            {color: '#111', weight: 2, dashArray: '6 5', opacity: 0.8});
      line.addTo(map);
      overlays['ground truth'] = line;
      fitLayers.push(line);
    } catch (e) {
      if (e.name !== 'AbortError') note(`ground truth: ${errorText(e)}`);
    }
  }
  try {
    const lm = await getJson(`/api/v1/surveys/${encodeURIComponent(surveyId)}/landmarks.geojson`,
                             {signal});
    if (lm.features.length) {
      const layer = landmarkLayer(lm).addTo(map);
      overlays['QR landmarks'] = layer;
    }
  } catch (e) {
    if (e.name !== 'AbortError') note(`landmarks: ${errorText(e)}`);
  }
  const placements = {};
  const drawn = [];
  await Promise.all(runs.map(async (r, i) => {
    try {
      const geo = await getJson(`/api/v1/runs/${r.id}/trajectory.geojson`, {signal});
      placements[r.id] = geo.features[0].properties.placement;
      const layer = geoJsonLayer(geo, () => ({color: colour(i), weight: 3, opacity: 0.9}));
      layer.bindTooltip(`run #${r.id} ${r.variant}`, {sticky: true});
      layer.addTo(map);
      overlays[`run #${r.id} ${r.variant}`] = layer;
      fitLayers.push(layer);
      drawn.push(r.id);
    } catch (e) {
      if (e.name !== 'AbortError') note(`run ${r.id}: ${errorText(e)}`);
    }
  }));
  mapDiv.dataset.trajectories = drawn.length;
  if (Object.keys(overlays).length) {
    L.control.layers(null, overlays, {collapsed: window.innerWidth < 700}).addTo(map);
  }
  fitTo(map, fitLayers.length ? fitLayers : Object.values(overlays));
  const legendRows = runs.map((r, i) =>
    `<div><span class="swatch" style="background:${colour(i)}"></span>#${r.id} ${
      r.variant.replace(/[<>&]/g, '')}</div>`).join('') +
    (survey.has_groundtruth ? '<div><span class="swatch dashed"></span>ground truth</div>' : '') +
    '<div><span class="swatch landmark"></span>QR landmark</div>';
  legendControl(legendRows).addTo(map);
  if (withGrid.length > 1) {
    document.getElementById('run-legend').append(h('label', {}, 'Occupancy grid: ',
      h('select', {onchange: (ev) => go(`#/compare?survey=${encodeURIComponent(surveyId)}&runs=${
        selected.join(',')}&grid=${ev.target.value}`)},
      withGrid.map((r) => h('option', {value: r.id, selected: r === gridRun}, `run #${r.id}`)))));
  } else if (!gridRun && runs.length) {
    document.getElementById('run-legend').append(
      h('p', {class: 'muted'}, 'None of these runs stores an occupancy grid (map.pgm).'));
  }

  // Metrics: one row per numeric leaf of any run's metrics.
  if (!runs.length) {
    metricsBox.replaceChildren(h('h2', {}, 'Metrics'), h('p', {class: 'empty'}, 'Pick runs to compare.'));
  } else {
    const perRun = runs.map((r) => Object.fromEntries(leaves(r.metrics || {})));
    const paths = [...new Set(perRun.flatMap((m) => Object.keys(m)))]
      .filter((p) => typeof perRun.find((m) => p in m)[p] === 'number')
      .sort((a, b) => metricRank(a) - metricRank(b) || a.localeCompare(b));
    const best = (p) => {
      if (!/(rmse|mean|median|max|error)/.test(p)) return null;
      const vals = perRun.map((m) => m[p]).filter((v) => typeof v === 'number');
      return vals.length > 1 ? Math.min(...vals) : null;
    };
    const header = ['metric', ...runs.map((r, i) => h('span', {},
      h('span', {class: 'swatch', style: `background:${colour(i)}`}), `#${r.id} ${r.variant}`))];
    const rows = [
      ['placement', ...runs.map((r) => placements[r.id] || '–')],
      ['seed', ...runs.map((r) => fmt(r.spec && r.spec.seed))],
      ...paths.map((p) => {
        const b = best(p);
        return [p, ...perRun.map((m) => {
          const v = m[p];
          return h('span', {class: v === b ? 'best' : ''}, fmt(v, 3));
        })];
      }),
    ];
    metricsBox.replaceChildren(...[h('h2', {}, 'Metrics'),
      paths.length ? null : h('p', {class: 'muted'},
        'No metrics: the survey has no ground truth to measure against.'),
      table(header, rows, 'metrics'),
      h('p', {class: 'muted small'}, 'Metres unless named; ATE of the map frame is after SE(2) ' +
        'alignment to the ground truth, ATE of the building frame without. The best value of ' +
        'an error row is bold.')].filter(Boolean));
  }

  // Options: what differs, then every run's effective options.
  const parts = [h('h2', {}, 'Options')];
  if (runs.length >= 2) {
    try {
      const cmp = await getJson(`/api/v1/runs/compare?ids=${runs.map((r) => r.id).join(',')}`, {signal});
      parts.push(cmp.differences.length
        ? table(['option', ...runs.map((r) => `#${r.id}`)],
                // null: the run's spec has no such option.
                cmp.differences.map((d) => [d.path, ...d.values.map((v) => v === null ? '–' : JSON.stringify(v))]))
        : h('p', {}, 'The runs have the same spec.'));
    } catch (e) {
      if (e.name !== 'AbortError') parts.push(errorBox(e, 'compare the specs'));
    }
  }
  for (const r of runs) {
    parts.push(h('details', {}, h('summary', {}, `run #${r.id} ${r.variant}: every option`),
      h('pre', {}, JSON.stringify(r.spec, null, 2)),
      r.summary && r.summary.text ? h('p', {class: 'muted'}, r.summary.text) : null));
  }
  optionsBox.replaceChildren(...parts.filter(Boolean));
  mapDiv.dataset.ready = 'true';
}
