// The REST API as the pages use it: every call carries the signed-in token,
// and every failure becomes an ApiError whose message a person can read.

const TOKEN_KEY = 'rfsurvey.token';

export function token() {
  return localStorage.getItem(TOKEN_KEY) || '';
}

export function setToken(value) {
  if (value) localStorage.setItem(TOKEN_KEY, value);
  else localStorage.removeItem(TOKEN_KEY);
}

export class ApiError extends Error {
  constructor(status, code, message, details) {
    super(message);
    this.status = status;
    this.code = code;
    this.details = details || {};
  }
}

function describe(status, body) {
  if (body && body.error && body.error.message) {
    return new ApiError(status, body.error.code, body.error.message, body.error.details);
  }
  const what = {
    401: 'the token was refused: sign in again',
    403: 'this token may not do that',
    404: 'not found',
    502: 'the server is unreachable (bad gateway)',
    503: 'the server is busy; try again',
  }[status] || `the server answered HTTP ${status}`;
  return new ApiError(status, 'http_' + status, what, {});
}

// fetch with the bearer token; throws ApiError on anything but 2xx/304.
export async function request(path, options = {}) {
  const headers = Object.assign({}, options.headers || {});
  if (token()) headers['Authorization'] = 'Bearer ' + token();
  let body = options.body;
  if (body !== undefined && typeof body !== 'string') {
    body = JSON.stringify(body);
    headers['Content-Type'] = 'application/json';
  }
  let res;
  try {
    res = await fetch(path, {method: options.method || 'GET', headers, body,
                             signal: options.signal});
  } catch (e) {
    if (e.name === 'AbortError') throw e;
    throw new ApiError(0, 'network', 'cannot reach the server (' + e.message + ')', {});
  }
  if (!res.ok) {
    let parsed = null;
    try { parsed = await res.json(); } catch (e) { parsed = null; }
    const err = describe(res.status, parsed);
    if (res.status === 401) window.dispatchEvent(new CustomEvent('rfs-unauthorized'));
    throw err;
  }
  return res;
}

export async function getJson(path, options) {
  const res = await request(path, options);
  try {
    return await res.json();
  } catch (e) {
    throw new ApiError(res.status, 'bad_json', 'the server sent something that is not JSON', {});
  }
}

export function postJson(path, body) {
  return getJson(path, {method: 'POST', body});
}

// An object URL for an image behind the token (an <img src> cannot send
// Authorization). The caller revokes it.
export async function blobUrl(path, signal) {
  const res = await request(path, {signal});
  const blob = await res.blob();
  return URL.createObjectURL(blob);
}

export function errorText(e) {
  if (e instanceof ApiError) {
    const field = e.details && (e.details.field || e.details.parameter);
    return e.message + (field ? ` (${field})` : '') + (e.status ? ` [HTTP ${e.status}]` : '');
  }
  return String(e && e.message ? e.message : e);
}
