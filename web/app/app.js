// The viewer's shell: sign-in, navigation by URL hash, and the pages.
import {getJson, setToken, token, errorText, ApiError} from './api.js';
import {h, mount, showBanner, errorBox, fmt, duration, table, go} from './ui.js';
import {comparePage} from './compare.js';
import {newRunPage, jobPage} from './runs.js';
import {fingerprintsPage, fingerprintMapPage, locatePage} from './fingerprints.js';
import {blobUrl} from './api.js';

// What the current page asks to be undone when another one opens.
const page = {controller: null, cleanups: []};

export function onLeave(fn) { page.cleanups.push(fn); }

function leave() {
  if (page.controller) page.controller.abort();
  for (const fn of page.cleanups.splice(0)) {
    try { fn(); } catch (e) { /* already gone */ }
  }
  page.controller = new AbortController();
  return page.controller.signal;
}

function signInPage() {
  const input = h('input', {type: 'password', id: 'token', name: 'token',
                            autocomplete: 'current-password', required: true,
                            placeholder: 'rfs_…', size: 50});
  const status = h('p', {class: 'muted', id: 'signin-status'});
  const form = h('form', {class: 'card narrow', id: 'signin-form'},
    h('h1', {}, 'Sign in'),
    h('p', {}, 'Paste an API token (', h('code', {}, 'rfsurvey token create --scope analyst'),
      '). It stays in this browser\'s local storage and goes with every API call.'),
    h('label', {for: 'token'}, 'Token'), input,
    h('div', {class: 'actions'}, h('button', {type: 'submit', class: 'primary'}, 'Sign in')),
    status);
  form.addEventListener('submit', async (ev) => {
    ev.preventDefault();
    const value = input.value.trim();
    if (!value) return;
    setToken(value);
    status.textContent = 'Checking the token…';
    try {
      await getJson('/api/v1/health');
      await getJson('/api/v1/surveys?limit=1');
      showBanner(null);
      updateWho();
      go('#/surveys');
    } catch (e) {
      setToken('');
      status.replaceChildren(errorBox(e, 'sign in'));
    }
  });
  mount(form);
  input.focus();
}

function updateWho() {
  const who = document.getElementById('who');
  if (!token()) {
    who.replaceChildren(h('a', {href: '#/signin'}, 'Sign in'));
    return;
  }
  who.replaceChildren(h('button', {class: 'link', id: 'signout', onclick: () => {
    setToken('');
    updateWho();
    go('#/signin');
  }}, 'Sign out'));
}

async function surveysPage(params, signal) {
  mount(h('h1', {}, 'Surveys'), h('p', {class: 'muted'}, 'Loading…'));
  const offset = Number(params.get('offset') || 0);
  let list;
  try {
    list = await getJson(`/api/v1/surveys?limit=50&offset=${offset}`, {signal});
  } catch (e) {
    return mount(h('h1', {}, 'Surveys'), errorBox(e, 'list the surveys'));
  }
  if (list.surveys.length === 0) {
    return mount(h('h1', {}, 'Surveys'),
                 h('p', {class: 'empty'}, 'No surveys yet. Upload one with ',
                   h('code', {}, 'rfsurvey upload'), ' or ingest one with ',
                   h('code', {}, 'rfsurvey ingest'), '.'));
  }
  const rows = list.surveys.map((s) => [
    h('a', {href: `#/surveys/${encodeURIComponent(s.id)}`}, s.id),
    [s.building, s.floor ? ` / ${s.floor}` : ''].join(''),
    duration(s.duration_s), `${fmt(s.distance_m, 1)} m`, fmt(s.frame_count),
    fmt(s.distinct_bssids), fmt(s.landmark_count), s.has_groundtruth ? 'yes' : 'no',
    h('a', {href: `#/compare?survey=${encodeURIComponent(s.id)}`}, 'runs'),
  ]);
  const pager = h('div', {class: 'actions'},
    offset > 0 ? h('a', {href: `#/surveys?offset=${Math.max(0, offset - 50)}`}, '← newer') : null,
    list.next_offset !== null ? h('a', {href: `#/surveys?offset=${list.next_offset}`}, 'older →') : null);
  mount(h('h1', {}, 'Surveys'),
        h('p', {class: 'muted'}, `${list.total} surveys`),
        table(['survey', 'building / floor', 'duration', 'distance', 'frames', 'APs',
               'landmarks', 'ground truth', ''], rows, 'surveys'),
        pager);
}

async function surveyPage(id, params, signal) {
  mount(h('h1', {}, id), h('p', {class: 'muted'}, 'Loading…'));
  let s, runs;
  try {
    [s, runs] = await Promise.all([
      getJson(`/api/v1/surveys/${encodeURIComponent(id)}`, {signal}),
      getJson(`/api/v1/surveys/${encodeURIComponent(id)}/runs?limit=100`, {signal}),
    ]);
  } catch (e) {
    return mount(h('h1', {}, id), errorBox(e, 'load the survey'));
  }
  const facts = table(['', ''], [
    ['robot', s.robot_id], ['building / floor', `${s.building} / ${s.floor}`],
    ['duration', duration(s.duration_s)], ['distance', `${fmt(s.distance_m, 1)} m`],
    ['frames', fmt(s.frame_count)], ['WiFi scans', fmt(s.wifi_scan_count)],
    ['access points', fmt(s.distinct_bssids)], ['landmarks', fmt(s.landmark_count)],
    ['ground truth', s.has_groundtruth ? 'yes' : 'no'],
    ['ingested', s.ingested_at], ['bundle', `${fmt(s.bundle_bytes)} bytes`],
  ], 'facts');
  const streams = table(['stream', 'rows'],
                        Object.entries(s.streams || {}).map(([k, v]) => [k, fmt(v)]), 'streams');
  const thumbs = h('div', {class: 'thumbs', id: 'thumbs'});
  const runRows = runs.runs.map((r) => [
    h('input', {type: 'checkbox', value: r.id, class: 'run-pick', 'aria-label': `run ${r.id}`}),
    `#${r.id}`, r.variant, r.state,
    r.metrics && r.metrics.ate_map ? `${fmt(r.metrics.ate_map.rmse, 3)} m` : '–',
  ]);
  const compare = h('button', {class: 'primary', onclick: () => {
    const ids = [...document.querySelectorAll('.run-pick:checked')].map((x) => x.value);
    go(`#/compare?survey=${encodeURIComponent(id)}` + (ids.length ? `&runs=${ids.join(',')}` : ''));
  }}, 'Compare selected runs');
  mount(h('h1', {}, `Survey ${id}`),
        h('div', {class: 'grid2'},
          h('section', {class: 'card'}, h('h2', {}, 'Summary'), facts),
          h('section', {class: 'card'}, h('h2', {}, 'Streams'), streams)),
        h('section', {class: 'card'}, h('h2', {}, 'Frames'), thumbs),
        h('section', {class: 'card'}, h('h2', {}, 'Runs'),
          runRows.length ? table(['', 'run', 'variant', 'state', 'ATE (map)'], runRows)
                         : h('p', {class: 'empty'}, 'No runs yet.'),
          h('div', {class: 'actions'}, compare,
            h('a', {class: 'button', href: `#/runs/new?survey=${encodeURIComponent(id)}`},
              'Start a run'))));
  loadThumbs(id, s.frame_count, thumbs, signal);
}

async function loadThumbs(id, count, box, signal) {
  if (!count) {
    box.replaceChildren(h('p', {class: 'empty'}, 'This survey has no camera frames.'));
    return;
  }
  const step = Math.max(1, Math.floor(count / 12));
  let frames;
  try {
    frames = await getJson(`/api/v1/surveys/${encodeURIComponent(id)}/frames?step=${step}&limit=12`,
                           {signal});
  } catch (e) {
    if (e.name !== 'AbortError') box.replaceChildren(errorBox(e, 'list the frames'));
    return;
  }
  const urls = [];
  onLeave(() => urls.forEach((u) => URL.revokeObjectURL(u)));
  for (const f of frames.frames) {
    const img = h('img', {alt: `frame ${f.index}`, width: 160, height: 120, loading: 'lazy'});
    const fig = h('figure', {}, img, h('figcaption', {}, `#${f.index}`));
    box.append(fig);
    blobUrl(`${f.rgb_url}?width=160`, signal).then((u) => {
      urls.push(u);
      img.src = u;
    }).catch((e) => {
      if (e.name !== 'AbortError') fig.replaceChildren(h('span', {class: 'error-text'}, errorText(e)));
    });
  }
}

async function route() {
  const signal = leave();
  const hash = location.hash || '#/surveys';
  const [path, qs] = hash.slice(1).split('?');
  const params = new URLSearchParams(qs || '');
  const parts = path.split('/').filter(Boolean).map(decodeURIComponent);
  for (const a of document.querySelectorAll('#nav a')) {
    a.classList.toggle('active', hash.startsWith(a.getAttribute('href').split('?')[0]));
  }
  if (!token() && parts[0] !== 'signin') return go('#/signin');
  try {
    switch (parts[0]) {
      case 'signin': return signInPage();
      case 'surveys':
        return parts[1] ? await surveyPage(parts[1], params, signal)
                        : await surveysPage(params, signal);
      case 'compare': return await comparePage(params, signal, onLeave);
      case 'runs': return await newRunPage(params, signal, onLeave);
      case 'jobs': return await jobPage(parts[1], params, signal, onLeave);
      case 'fingerprints':
        return parts[1] ? await fingerprintMapPage(parts[1], params, signal, onLeave)
                        : await fingerprintsPage(params, signal);
      case 'locate': return await locatePage(params, signal, onLeave);
      default: return go('#/surveys');
    }
  } catch (e) {
    if (e.name === 'AbortError') return;
    mount(errorBox(e, 'show this page'));
  }
}

window.addEventListener('rfs-unauthorized', () => {
  showBanner('The server refused the token (401): sign in again.');
});
window.addEventListener('unhandledrejection', (ev) => {
  if (ev.reason && ev.reason.name === 'AbortError') {
    ev.preventDefault();
    return;
  }
  showBanner(errorText(ev.reason));
});
window.addEventListener('hashchange', route);
function start() {
  updateWho();
  route();
}
if (document.readyState === 'loading') window.addEventListener('DOMContentLoaded', start);
else start();
export {ApiError};
