// DOM helpers: elements are built, never parsed from strings, so no survey
// id or SSID can inject markup.
import {errorText} from './api.js';

export function h(tag, attrs, ...children) {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k === 'class') el.className = v;
    else if (k.startsWith('on') && typeof v === 'function') el.addEventListener(k.slice(2), v);
    else if (k === 'dataset') Object.assign(el.dataset, v);
    else if (v === true) el.setAttribute(k, '');
    else el.setAttribute(k, String(v));
  }
  for (const c of children.flat(Infinity)) {
    if (c === undefined || c === null || c === false) continue;
    el.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return el;
}

// Replaces #main's content; null, undefined and false children are left out
// (replaceChildren would print them as text), as in h().
export function mount(...children) {
  const main = document.getElementById('main');
  main.replaceChildren(...children.flat(Infinity).filter(
    (c) => c !== undefined && c !== null && c !== false));
  return main;
}

export function showBanner(message, kind = 'error') {
  const b = document.getElementById('banner');
  if (!message) {
    b.hidden = true;
    b.replaceChildren();
    return;
  }
  b.hidden = false;
  b.className = 'banner ' + kind;
  b.replaceChildren(h('span', {}, message),
                    h('button', {class: 'link', onclick: () => showBanner(null)}, 'dismiss'));
}

// A readable error box in place of content that failed to load.
export function errorBox(e, what) {
  return h('div', {class: 'error-box', role: 'alert'},
           h('strong', {}, what ? `Could not ${what}: ` : 'Error: '), errorText(e));
}

export function fmt(v, digits = 2) {
  if (v === null || v === undefined) return '–';
  if (typeof v === 'number') {
    if (Number.isInteger(v)) return v.toLocaleString('en');
    return v.toFixed(digits);
  }
  if (typeof v === 'boolean') return v ? 'yes' : 'no';
  return String(v);
}

export function duration(s) {
  if (s === null || s === undefined) return '–';
  const m = Math.floor(s / 60);
  return m > 0 ? `${m} min ${Math.round(s - 60 * m)} s` : `${s.toFixed(1)} s`;
}

export function table(headers, rows, cls = '') {
  return h('div', {class: 'table-wrap'},
           h('table', {class: cls},
             h('thead', {}, h('tr', {}, headers.map((x) => h('th', {}, x)))),
             h('tbody', {}, rows.map((r) => h('tr', {}, r.map((c) => h('td', {}, c)))))));
}

export function query() {
  const hash = location.hash || '';
  const i = hash.indexOf('?');
  return new URLSearchParams(i >= 0 ? hash.slice(i + 1) : '');
}

export function go(hash) {
  if (location.hash === hash) window.dispatchEvent(new HashChangeEvent('hashchange'));
  else location.hash = hash;
}
