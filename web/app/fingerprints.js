// Fingerprint maps: the list, one map's AP heatmaps over its sites, and the
// locate panel. Without fingerprint maps on the server (501 or an empty
// list) the pages say so plainly.
import {getJson, postJson, errorText, ApiError} from './api.js';
import {h, mount, errorBox, fmt, table, go} from './ui.js';
import {buildingMap, authTileLayer, landmarkLayer, geoJsonLayer, legendControl, fitTo,
        leaflet, ll} from './map.js';

function noMaps(e) {
  if (e instanceof ApiError && e.status === 501) {
    return h('div', {class: 'notice', id: 'no-fingerprints'},
      h('strong', {}, 'No fingerprint maps on this server: '), e.message, '.');
  }
  return errorBox(e, 'list the fingerprint maps');
}

export async function fingerprintsPage(params, signal) {
  mount(h('h1', {}, 'Fingerprint maps'), h('p', {class: 'muted'}, 'Loading…'));
  let list;
  try {
    list = await getJson('/api/v1/fingerprint-maps', {signal});
  } catch (e) {
    return mount(h('h1', {}, 'Fingerprint maps'), noMaps(e));
  }
  if (!list.fingerprint_maps.length) {
    return mount(h('h1', {}, 'Fingerprint maps'),
                 h('p', {class: 'empty', id: 'no-fingerprints'}, 'No fingerprint maps yet.'));
  }
  mount(h('h1', {}, 'Fingerprint maps'),
        table(['map', 'survey', 'building / floor', 'sites', 'APs', 'created'],
              list.fingerprint_maps.map((m) => [
                h('a', {href: `#/fingerprints/${encodeURIComponent(m.id)}`}, m.name || m.id),
                m.survey_id, `${m.building} / ${m.floor}`, fmt(m.site_count), fmt(m.ap_count),
                m.created_at || '–'])));
}

function legendHtml(legend, ap) {
  const stops = legend.stops.map((s, i) =>
    `${s.color} ${Math.round(100 * i / (legend.stops.length - 1))}%`).join(', ');
  const esc = (t) => String(t).replace(/[<>&"]/g, '');
  return `<div class="legend-title">${esc(ap)}</div>
    <div class="ramp" style="background:linear-gradient(to right, ${stops})"></div>
    <div class="ramp-labels"><span>${legend.min_dbm} dBm</span><span>${legend.max_dbm} dBm</span></div>`;
}

export async function fingerprintMapPage(id, params, signal, onLeave) {
  mount(h('h1', {}, `Fingerprint map ${id}`), h('p', {class: 'muted'}, 'Loading…'));
  let m;
  try {
    m = await getJson(`/api/v1/fingerprint-maps/${encodeURIComponent(id)}`, {signal});
  } catch (e) {
    return mount(h('h1', {}, `Fingerprint map ${id}`), noMaps(e));
  }
  const aps = [...m.aps].sort((a, b) => b.site_count - a.site_count);
  const current = params.get('ap') || (aps[0] && aps[0].bssid);
  const select = h('select', {id: 'ap-select', onchange: (ev) =>
    go(`#/fingerprints/${encodeURIComponent(id)}?ap=${encodeURIComponent(ev.target.value)}`)},
    aps.map((a) => h('option', {value: a.bssid, selected: a.bssid === current},
      `${a.ssid || '(hidden)'} ${a.bssid} — ${a.site_count} sites`)));
  const mapDiv = h('div', {class: 'map', id: 'fp-map'});
  const status = h('div', {class: 'map-status'});
  mount(h('h1', {}, m.name || `Fingerprint map ${id}`),
        h('p', {class: 'muted'}, `${m.site_count} sites, ${m.aps.length} APs, survey ${m.survey_id}`),
        h('label', {for: 'ap-select'}, 'Access point: '), select,
        h('div', {class: 'map-col'}, mapDiv, status),
        h('p', {}, h('a', {href: `#/locate?map=${encodeURIComponent(id)}`}, 'Locate with this map')));
  if (!current) return;
  const map = buildingMap(mapDiv);
  onLeave(() => { map.stop(); map.remove(); });
  const heat = authTileLayer(
    `/api/v1/fingerprint-maps/${encodeURIComponent(id)}/aps/${encodeURIComponent(current)}/tiles/{z}/{x}/{y}.png`,
    {opacity: 0.9}, (e) => status.replaceChildren(h('span', {class: 'error-text'}, errorText(e))));
  heat.addTo(map);
  legendControl(legendHtml(m.legend, current)).addTo(map);
  try {
    const sites = await getJson(`/api/v1/fingerprint-maps/${encodeURIComponent(id)}/sites.geojson?bssid=${
      encodeURIComponent(current)}`, {signal});
    const L = leaflet();
    const layer = geoJsonLayer(sites, null, (f, latlng) => L.circleMarker(latlng, {
      radius: 3, color: '#222', weight: 1, fillColor: '#fff', fillOpacity: 1,
    }).bindTooltip(`${fmt(f.properties.mean_rssi_dbm, 1)} dBm (${f.properties.samples} samples)`));
    layer.addTo(map);
    fitTo(map, [layer]);
  } catch (e) {
    if (e.name !== 'AbortError') status.replaceChildren(errorBox(e, 'load the sites'));
  }
}

// "aa:bb:cc:dd:ee:ff -61" per line, or the JSON of a locate query.
function parseReadings(text) {
  const t = text.trim();
  if (!t) throw new Error('paste readings first: one "bssid rssi_dbm" per line');
  if (t.startsWith('{') || t.startsWith('[')) {
    const j = JSON.parse(t);
    return Array.isArray(j) ? {scans: j} : j;
  }
  const readings = t.split('\n').map((line, i) => {
    const parts = line.trim().split(/[\s,;]+/);
    if (parts.length < 2 || !Number.isFinite(Number(parts[1]))) {
      throw new Error(`line ${i + 1}: expected "bssid rssi_dbm"`);
    }
    return {bssid: parts[0], rssi_dbm: Number(parts[1])};
  });
  return {scans: [{readings}]};
}

// The ground truth at time t (linear between samples), or null.
function truthAt(poses, t) {
  if (!poses || !poses.length || t < poses[0][0] || t > poses[poses.length - 1][0]) return null;
  let lo = 0, hi = poses.length - 1;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (poses[mid][0] <= t) lo = mid; else hi = mid;
  }
  const a = poses[lo], b = poses[hi];
  const f = b[0] === a[0] ? 0 : (t - a[0]) / (b[0] - a[0]);
  return [a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2])];
}

export async function locatePage(params, signal, onLeave) {
  mount(h('h1', {}, 'Locate'), h('p', {class: 'muted'}, 'Loading…'));
  let maps = null, mapsError = null, surveys;
  try {
    surveys = await getJson('/api/v1/surveys?limit=200', {signal});
  } catch (e) {
    return mount(h('h1', {}, 'Locate'), errorBox(e, 'list the surveys'));
  }
  try {
    maps = (await getJson('/api/v1/fingerprint-maps', {signal})).fingerprint_maps;
  } catch (e) {
    if (e.name === 'AbortError') return;
    mapsError = e;
  }
  const mapSelect = h('select', {id: 'locate-map'},
    h('option', {value: ''}, 'any map (the localiser picks)'),
    (maps || []).map((m) => h('option', {value: m.id, selected: m.id === params.get('map')},
                              m.name || m.id)));
  const surveySelect = h('select', {id: 'locate-survey'},
    surveys.surveys.map((s) => h('option', {value: s.id}, `${s.id}${s.has_groundtruth ? ' (ground truth)' : ''}`)));
  const start = h('input', {type: 'range', id: 'locate-start', min: 0, max: 1, step: 'any', value: 0.5});
  const windowS = h('input', {type: 'number', id: 'locate-window', value: 10, min: 1, max: 120, step: 1});
  const windowLabel = h('span', {class: 'muted', id: 'locate-window-label'});
  const paste = h('textarea', {id: 'locate-paste', rows: 5, placeholder: 'aa:bb:cc:dd:ee:01 -61\naa:bb:cc:dd:ee:02 -74'});
  const result = h('div', {id: 'locate-result', 'aria-live': 'polite'});
  const mapDiv = h('div', {class: 'map small-map', id: 'locate-map-view'});
  const useWindow = h('input', {type: 'radio', name: 'source', id: 'src-window', value: 'window', checked: true});
  const usePaste = h('input', {type: 'radio', name: 'source', id: 'src-paste', value: 'paste'});
  const button = h('button', {class: 'primary', id: 'locate-button'}, 'Locate');
  mount(h('h1', {}, 'Locate'),
        mapsError ? noMaps(mapsError) : (maps.length ? null :
          h('div', {class: 'notice', id: 'no-fingerprints'}, 'No fingerprint maps yet: the server cannot locate.')),
        h('div', {class: 'split'},
          h('section', {class: 'card side'},
            h('div', {class: 'field'}, h('label', {for: 'locate-map'}, 'Fingerprint map'), mapSelect),
            h('fieldset', {}, h('legend', {}, 'Readings'),
              h('label', {}, useWindow, ' a held-out scan window of a survey'),
              h('div', {class: 'field'}, surveySelect),
              h('div', {class: 'field'}, h('label', {for: 'locate-start'}, 'Window start'), start, windowLabel),
              h('div', {class: 'field'}, h('label', {for: 'locate-window'}, 'Window length (s)'), windowS),
              h('label', {}, usePaste, ' pasted readings'), paste),
            h('div', {class: 'actions'}, button), result),
          h('div', {class: 'map-col'}, mapDiv)));

  const map = buildingMap(mapDiv);
  onLeave(() => { map.stop(); map.remove(); });
  const L = leaflet();
  const marks = L.layerGroup().addTo(map);
  let context = null;
  const survey = () => surveys.surveys.find((s) => s.id === surveySelect.value);
  // Locate waits for the survey's ground truth, which gives the true position.
  const loadContext = async () => {
    button.disabled = true;
    const s = survey();
    context = {survey: s, gt: null};
    marks.clearLayers();
    try {
      const lm = await getJson(`/api/v1/surveys/${encodeURIComponent(s.id)}/landmarks.geojson`, {signal});
      const layer = landmarkLayer(lm).addTo(marks);
      if (s.has_groundtruth) {
        context.gt = (await getJson(`/api/v1/surveys/${encodeURIComponent(s.id)}/groundtruth?format=json`,
                                    {signal})).poses;
        const line = L.polyline(context.gt.map((p) => ll(p[1], p[2])),
                                {color: '#888', weight: 1.5, dashArray: '4 4'}).addTo(marks);
        fitTo(map, [line]);
      } else {
        fitTo(map, [layer]);
      }
    } catch (e) {
      if (e.name !== 'AbortError') result.replaceChildren(errorBox(e, 'load the survey'));
    }
    button.disabled = false;
    showWindow();
  };
  const windowRange = () => {
    const s = survey();
    const len = Number(windowS.value || 10) * 1e9;
    const span = Math.max(0, s.end_time_ns - s.start_time_ns - len);
    const from = s.start_time_ns + Number(start.value) * span;
    return [Math.round(from), Math.round(from + len)];
  };
  const showWindow = () => {
    const s = survey();
    const [a, b] = windowRange();
    windowLabel.textContent = ` ${((a - s.start_time_ns) / 1e9).toFixed(0)}–${((b - s.start_time_ns) / 1e9).toFixed(0)} s`;
  };
  surveySelect.addEventListener('change', loadContext);
  start.addEventListener('input', showWindow);
  windowS.addEventListener('input', showWindow);
  button.addEventListener('click', async () => {
    result.replaceChildren(h('p', {class: 'muted'}, 'Locating…'));
    let query, truth = null;
    try {
      if (usePaste.checked) {
        query = parseReadings(paste.value);
      } else {
        const [a, b] = windowRange();
        const wifi = await getJson(`/api/v1/surveys/${encodeURIComponent(survey().id)}/wifi?from_ns=${a}&to_ns=${b}&limit=600`, {signal});
        if (!wifi.scans.length) throw new Error('no WiFi scans in this window');
        query = {scans: wifi.scans.map((s) => ({t_ns: s.t_ns, readings: s.readings.map((r) => ({
          bssid: r.bssid, rssi_dbm: r.rssi_dbm, ...(r.noise_dbm !== null ? {noise_dbm: r.noise_dbm} : {}),
        }))}))};
        truth = context && context.gt ? truthAt(context.gt, (a + b) / 2) : null;
      }
      if (mapSelect.value) query.map_id = mapSelect.value;
      const r = await postJson('/api/v1/locate', query);
      marks.eachLayer((l) => { if (l.options && l.options.located) marks.removeLayer(l); });
      const at = ll(r.position.x_m, r.position.y_m);
      L.circle(at, {radius: r.uncertainty_m, color: '#d62728', fillOpacity: 0.15, located: true}).addTo(marks);
      L.circleMarker(at, {radius: 5, color: '#d62728', fillOpacity: 1, located: true})
        .bindTooltip('estimate').addTo(marks);
      const lines = [h('p', {}, `Estimate (${r.method}, map ${r.map_id}): x ${fmt(r.position.x_m, 2)} m, y ${
        fmt(r.position.y_m, 2)} m, ± ${fmt(r.uncertainty_m, 2)} m`)];
      if (truth) {
        L.circleMarker(ll(truth[0], truth[1]), {radius: 5, color: '#111', fillColor: '#2ca02c',
                                                fillOpacity: 1, located: true})
          .bindTooltip('true position').addTo(marks);
        const err = Math.hypot(truth[0] - r.position.x_m, truth[1] - r.position.y_m);
        lines.push(h('p', {}, `True position: x ${fmt(truth[0], 2)} m, y ${fmt(truth[1], 2)} m — error ${fmt(err, 2)} m`));
      }
      // The estimate's circle and the true position in view.
      const u = Math.max(r.uncertainty_m, 1);
      const box = L.latLngBounds(ll(r.position.x_m - u, r.position.y_m - u),
                                 ll(r.position.x_m + u, r.position.y_m + u));
      if (truth) box.extend(ll(truth[0], truth[1]));
      map.fitBounds(box.pad(0.2), {animate: false});
      result.replaceChildren(...lines);
    } catch (e) {
      if (e.name === 'AbortError') return;
      result.replaceChildren(e instanceof ApiError && e.status === 501
        ? h('div', {class: 'notice'}, h('strong', {}, 'Locate is not available: '), e.message)
        : errorBox(e, 'locate'));
    }
  });
  await loadContext();
}
