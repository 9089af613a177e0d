// The web viewer in Debian's headless chromium, driven by playwright-core
// (no browser download). tests/browser_test.cc prepares a data directory
// (a simulated survey, two odometry runs from `rfsurvey run`, a run with an
// occupancy grid), starts `rfsurvey serve` and runs:
//   node viewer_test.cjs URL TOKEN SURVEY_ID OUT_DIR
// It signs in, lists the surveys, opens the survey and the comparison of
// its runs (tiles must load, every trajectory must be drawn), starts a run
// and watches it finish, uses the locate panel, checks a phone-width layout,
// saves screenshots to OUT_DIR and fails on any console error. Prints one
// JSON line with what it measured.
'use strict';
const {chromium} = require('playwright-core');
const fs = require('fs');
const path = require('path');

const [url, token, surveyId, outDir] = process.argv.slice(2);
if (!url || !token || !surveyId || !outDir) {
  console.error('usage: node viewer_test.cjs URL TOKEN SURVEY_ID OUT_DIR');
  process.exit(2);
}
fs.mkdirSync(outDir, {recursive: true});

function check(condition, message) {
  if (!condition) throw new Error('check failed: ' + message);
}

async function main() {
  const started = Date.now();
  const browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
           '--disable-background-networking', '--disable-component-update', '--disable-sync',
           '--disable-dev-shm-usage'],
    timeout: 30000,
  });
  const summary = {};
  try {
    const context = await browser.newContext({viewport: {width: 1280, height: 860}});
    const page = await context.newPage();
    page.setDefaultTimeout(20000);
    // Console errors, uncaught exceptions and failed requests, by phase: the
    // fingerprint phase expects the server's 501s (Chromium logs every
    // non-2xx fetch as a console error), nothing else may fail.
    let phase = 'start';
    const problems = [];
    page.on('console', (m) => {
      if (m.type() !== 'error') return;
      const text = m.text();
      if (phase === 'fingerprints' && /status of 501/.test(text)) return;
      if (phase === 'run-form' && /status of 400/.test(text)) return;
      problems.push(`[${phase}] console: ${text}`);
    });
    page.on('pageerror', (e) => problems.push(`[${phase}] exception: ${e.message}`));
    page.on('requestfailed', (r) => {
      if (r.failure() && /ERR_ABORTED/.test(r.failure().errorText)) return;  // Navigated away.
      problems.push(`[${phase}] request failed: ${r.url()} ${r.failure() && r.failure().errorText}`);
    });
    const tiles = [];
    // (Chromium hands a fetch body read as a blob to the page without a
    // copy for the driver, so the size comes from Content-Length.)
    page.on('response', (r) => {
      if (!/\/tiles\/-?\d+\/-?\d+\/-?\d+\.png$/.test(r.url())) return;
      tiles.push({status: r.status(), size: Number(r.headers()['content-length'] || 0),
                  type: r.headers()['content-type']});
    });

    // Sign in.
    phase = 'signin';
    await page.goto(url + '/');
    await page.waitForSelector('#signin-form');
    await page.fill('#token', 'rfs_not_a_token');
    phase = 'signin-bad';
    await page.click('#signin-form button[type=submit]');
    await page.waitForSelector('#signin-status .error-box');
    const refused = await page.textContent('#signin-status');
    check(/401|refused|unknown/.test(refused), 'a bad token is refused readably: ' + refused);
    problems.splice(0, problems.length,
                    ...problems.filter((p) => !/status of 401/.test(p)));
    phase = 'signin';
    await page.fill('#token', token);
    await page.click('#signin-form button[type=submit]');
    await page.waitForSelector('table.surveys');
    check(await page.evaluate(() => localStorage.getItem('rfsurvey.token')) === token,
          'the token is in localStorage');

    // Surveys list.
    phase = 'surveys';
    const listed = await page.textContent('table.surveys');
    check(listed.includes(surveyId), 'the surveys list shows ' + surveyId);
    await page.screenshot({path: path.join(outDir, 'surveys.png')});

    // The survey page with its frame thumbnails.
    phase = 'survey';
    await page.click(`table.surveys a[href="#/surveys/${surveyId}"]`);
    await page.waitForSelector('#thumbs img');
    await page.waitForFunction(() => [...document.querySelectorAll('#thumbs img')]
      .some((i) => i.complete && i.naturalWidth > 0), null, {timeout: 15000});
    summary.thumbnails = await page.$$eval('#thumbs img', (imgs) =>
      imgs.filter((i) => i.naturalWidth > 0).length);
    check(summary.thumbnails > 0, 'frame thumbnails load');

    // Runs compared on one map.
    phase = 'compare';
    const runIds = await page.$$eval('.run-pick', (xs) => xs.map((x) => x.value));
    check(runIds.length >= 3, 'the survey lists its runs: ' + runIds.join(','));
    for (const id of runIds) await page.check(`.run-pick[value="${id}"]`);
    await page.click('text=Compare selected runs');
    await page.waitForSelector('#compare-map[data-ready="true"]');
    await page.waitForFunction(() => document.querySelectorAll(
      '#compare-map img.leaflet-tile-loaded').length >= 2, null, {timeout: 15000});
    summary.trajectories = Number(await page.getAttribute('#compare-map', 'data-trajectories'));
    check(summary.trajectories === runIds.length,
          `every run's trajectory is drawn (${summary.trajectories} of ${runIds.length})`);
    summary.paths = await page.$$eval('#compare-map .leaflet-overlay-pane path',
                                      (ps) => ps.filter((p) => (p.getAttribute('d') || '').length > 20).length);
    check(summary.paths >= runIds.length + 1, `trajectories and ground truth are SVG paths (${summary.paths})`);
    const okTiles = tiles.filter((t) => t.status === 200 && t.size > 0 && t.type === 'image/png');
    summary.tiles = {requested: tiles.length, ok: okTiles.length};
    check(okTiles.length >= 2, `occupancy tiles load (${JSON.stringify(summary.tiles)}: ${
      JSON.stringify(tiles.slice(0, 3))})`);
    summary.tile_images = await page.$$eval('#compare-map img.leaflet-tile-loaded',
      (imgs) => imgs.filter((i) => i.naturalWidth === 256 && i.naturalHeight === 256).length);
    check(summary.tile_images >= 2, `tile images decode to 256 x 256 (${summary.tile_images})`);
    check(tiles.every((t) => t.status === 200 || t.status === 304),
          'no tile failed: ' + JSON.stringify(tiles.filter((t) => t.status >= 400)));
    const metrics = await page.textContent('#metrics');
    check(/ate_map\.rmse/.test(metrics), 'the metrics table shows ATE');
    check(/drift_rad_per_m/.test(await page.textContent('#options')), 'the options differences show');
    await page.waitForTimeout(300);  // Tiles fade in.
    await page.screenshot({path: path.join(outDir, 'compare.png')});
    const compareHash = await page.evaluate(() => location.hash);

    // Start a run: a bad option is refused with a readable message at its
    // field, a good one runs and finishes.
    phase = 'run-form';
    await page.goto(`${url}/#/runs/new?survey=${encodeURIComponent(surveyId)}`);
    await page.waitForSelector('#run-form [data-option="drift_rad_per_m"]');
    await page.selectOption('#run-variant', 'odometry');
    await page.fill('[data-option="drift_rad_per_m"]', '5');
    await page.click('#run-submit');
    await page.waitForSelector('.field.invalid');
    const fieldError = await page.textContent('.field.invalid .field-error');
    check(fieldError.length > 0, 'the refused option shows its error');
    check(/HTTP 400/.test(await page.textContent('#run-status')), 'the 400 is shown');
    phase = 'run';
    await page.fill('[data-option="drift_rad_per_m"]', '0.002');
    await page.click('#run-submit');
    await page.waitForFunction(() => location.hash.startsWith('#/jobs/'));
    await page.waitForSelector('#main[data-job-state]', {timeout: 30000});
    const jobState = await page.getAttribute('#main', 'data-job-state');
    check(jobState === 'done', 'the new run finished: ' + jobState);
    summary.job_progress = await page.$eval('#job-progress', (p) => p.value);
    check(summary.job_progress === 1, 'progress reached 1');
    await page.click('#job-compare');
    await page.waitForSelector('#compare-map[data-ready="true"]');

    // Fingerprint maps and locate: the server has none yet, and says so.
    phase = 'fingerprints';
    await page.goto(`${url}/#/fingerprints`);
    await page.waitForSelector('#no-fingerprints');
    await page.goto(`${url}/#/locate`);
    await page.waitForSelector('#locate-button');
    await page.click('#locate-button');
    await page.waitForSelector('#locate-result .notice, #locate-result .error-box');
    const locateText = await page.textContent('#locate-result');
    check(/not available/.test(locateText), 'locate without a localiser says so: ' + locateText);
    // The panel's drawing, with the server's answer stood in by the test.
    await page.route('**/api/v1/locate', (route) => route.fulfill({
      status: 200, contentType: 'application/json',
      body: JSON.stringify({map_id: 'test', position: {x_m: 2, y_m: 1, frame: 'building'},
                            uncertainty_m: 1.5, method: 'stand-in'}),
    }));
    await page.click('#locate-button');
    await page.waitForFunction(() => /Estimate/.test(document.querySelector('#locate-result').textContent));
    const located = await page.textContent('#locate-result');
    check(/True position/.test(located), 'the true position is shown for a survey with ground truth: ' + located);
    summary.locate_circles = await page.$$eval('#locate-map-view .leaflet-overlay-pane path',
                                               (ps) => ps.length);
    await page.screenshot({path: path.join(outDir, 'locate.png')});
    await page.unroute('**/api/v1/locate');

    // Phone width.
    phase = 'phone';
    await page.setViewportSize({width: 390, height: 844});
    await page.goto(`${url}/${compareHash}`);
    await page.waitForSelector('#compare-map[data-ready="true"]');
    const overflow = await page.evaluate(() =>
      document.documentElement.scrollWidth - window.innerWidth);
    check(overflow <= 1, `no horizontal scrolling at phone width (${overflow} px too wide)`);
    await page.screenshot({path: path.join(outDir, 'compare-phone.png'), fullPage: true});
    await page.goto(`${url}/#/surveys`);
    await page.waitForSelector('table.surveys');
    const pageOverflow = await page.evaluate(() =>
      document.documentElement.scrollWidth - window.innerWidth);
    check(pageOverflow <= 1, `the surveys page fits a phone (${pageOverflow} px too wide)`);

    // Signing out forgets the token.
    phase = 'signout';
    await page.click('#signout');
    await page.waitForSelector('#signin-form');
    check(await page.evaluate(() => localStorage.getItem('rfsurvey.token')) === null,
          'sign-out clears the token');

    check(problems.length === 0, 'no console errors:\n  ' + problems.join('\n  '));
    summary.seconds = (Date.now() - started) / 1000;
    console.log(JSON.stringify(summary));
  } finally {
    await browser.close();
  }
}

main().catch((e) => {
  console.error(e.stack || String(e));
  process.exit(1);
});
