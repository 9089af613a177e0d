// The web viewer in Debian's headless chromium, driven by playwright-core
// (no browser download). tests/browser_test.cc prepares a data directory
// (a simulated survey, two odometry runs from `rfsurvey run`, a run with an
// occupancy grid), starts `rfsurvey serve` and runs:
//   node viewer_test.cjs URL TOKEN SURVEY_ID OUT_DIR
// It signs in, lists the surveys, opens the survey and the comparison of
// its runs (tiles must load, every trajectory must be drawn), starts a run
// and watches it finish, uses the locate panel, checks a phone-width layout,
// saves screenshots to OUT_DIR and fails on any console error, on any of the
// viewer's own files (the page, its modules, Leaflet) answering other than
// 200/304, and on a page whose visible text shows a stray null, undefined,
// NaN or [object Object]. Prints one JSON line with what it measured.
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
    // run form expects its 400 (Chromium logs every non-2xx fetch as a
    // console error), nothing else may fail.
    let phase = 'start';
    const problems = [];
    page.on('console', (m) => {
      if (m.type() !== 'error') return;
      const text = m.text();
      if (phase === 'run-form' && /status of 400/.test(text)) return;
      problems.push(`[${phase}] console: ${text}`);
    });
    page.on('pageerror', (e) => problems.push(`[${phase}] exception: ${e.message}`));
    page.on('requestfailed', (r) => {
      if (r.failure() && /ERR_ABORTED/.test(r.failure().errorText)) return;  // Navigated away.
      problems.push(`[${phase}] request failed: ${r.url()} ${r.failure() && r.failure().errorText}`);
    });
    // Every answer of the server, by phase: the viewer's files must all be
    // 200 (or 304), the API only fails where a phase expects it.
    const answers = [];
    page.on('response', (r) => {
      if (!r.url().startsWith(url)) return;
      answers.push({phase, path: new URL(r.url()).pathname, status: r.status()});
    });
    // The visible text of #main, checked on every page the test visits.
    const pagesRead = [];
    const checkVisibleText = async (name) => {
      const text = await page.innerText('#main');
      const stray = /(^|[\s:(])(null|undefined|NaN|\[object Object\])($|[\s.,)])/m.exec(text);
      check(!stray, `the ${name} page shows a stray '${stray && stray[2]}': ...${
        stray && text.slice(Math.max(0, stray.index - 200), stray.index + 100)}...`);
      pagesRead.push(name);
    };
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
    await checkVisibleText('surveys');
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
    await checkVisibleText('survey');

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
    await checkVisibleText('compare');
    await page.waitForTimeout(300);  // Tiles fade in.
    await page.screenshot({path: path.join(outDir, 'compare.png')});
    const compareHash = await page.evaluate(() => location.hash);

    // Start a run: a bad option is refused with a readable message at its
    // field, a good one runs and finishes.
    phase = 'run-form';
    await page.goto(`${url}/#/runs/new?survey=${encodeURIComponent(surveyId)}&variant=odometry`);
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
    await checkVisibleText('job');
    await page.click('#job-compare');
    await page.waitForSelector('#compare-map[data-ready="true"]');

    // Fingerprint maps: the map built from the floor-plan run, an AP's
    // heatmap over its sites, then the locate panel on a held-out window.
    phase = 'fingerprints';
    await page.goto(`${url}/#/fingerprints`);
    await page.waitForSelector('a[href^="#/fingerprints/"]');
    await page.click('a[href^="#/fingerprints/"]');
    await page.waitForSelector('#ap-select');
    summary.aps = await page.$$eval('#ap-select option', (os) => os.length);
    check(summary.aps > 5, `the AP selector lists the map's APs (${summary.aps})`);
    await page.waitForFunction(() => document.querySelectorAll(
      '#fp-map img.leaflet-tile-loaded').length >= 1, null, {timeout: 15000});
    await page.waitForFunction(() => document.querySelectorAll(
      '#fp-map .leaflet-overlay-pane path').length >= 5, null, {timeout: 15000});
    summary.heatmap_sites = await page.$$eval('#fp-map .leaflet-overlay-pane path', (ps) => ps.length);
    await checkVisibleText('fingerprint map');
    await page.waitForTimeout(300);
    await page.screenshot({path: path.join(outDir, 'fingerprints.png')});
    await page.goto(`${url}/#/fingerprints`);
    await page.waitForSelector('a[href^="#/fingerprints/"]');
    await checkVisibleText('fingerprint maps');
    await page.goto(`${url}/#/locate`);
    await page.waitForSelector('#locate-button:not([disabled])');
    // The title, then the form: nothing in between.
    const locateText = await page.innerText('#main');
    check(/^Locate\s*\n\s*Fingerprint map/.test(locateText),
          'the Locate page starts with its title and its form: ' +
          JSON.stringify(locateText.slice(0, 80)));
    await checkVisibleText('locate');
    await page.click('#locate-button');
    await page.waitForFunction(() => /Estimate|Could not/.test(
      document.querySelector('#locate-result').textContent));
    const located = await page.textContent('#locate-result');
    check(/Estimate \(kl, map /.test(located), 'the server locates the window: ' + located);
    check(/True position/.test(located), 'the true position is shown for a survey with ground truth: ' + located);
    await checkVisibleText('located');
    const err = /error ([0-9.]+) m/.exec(located);
    summary.locate_error_m = err ? Number(err[1]) : null;
    check(err && Number(err[1]) < 5, 'the estimate is within 5 m of the truth: ' + located);
    summary.locate_circles = await page.$$eval('#locate-map-view .leaflet-overlay-pane path',
                                               (ps) => ps.length);
    await page.screenshot({path: path.join(outDir, 'locate.png')});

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
    // The viewer's own files: every one answered 200 (304 on revalidation),
    // Leaflet's script, stylesheet and images among them.
    const files = answers.filter((a) => a.path === '/' || a.path.startsWith('/web/'));
    const badFiles = files.filter((a) => a.status !== 200 && a.status !== 304);
    check(badFiles.length === 0, 'viewer files that failed: ' + JSON.stringify(badFiles));
    for (const needed of ['/', '/web/app.js', '/web/style.css', '/web/vendor/leaflet/leaflet.js',
                          '/web/vendor/leaflet/leaflet.css']) {
      check(files.some((a) => a.path === needed && a.status === 200), needed + ' was loaded');
    }
    const expected = {'signin-bad': [401], 'run-form': [400]};
    const badApi = answers.filter((a) => a.status >= 400 &&
                                  !(expected[a.phase] || []).includes(a.status));
    check(badApi.length === 0, 'unexpected error answers: ' + JSON.stringify(badApi));
    summary.viewer_files = new Set(files.map((a) => a.path)).size;
    summary.pages_read = pagesRead.length;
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
