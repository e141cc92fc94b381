// The dashboard used as a person would, in Debian's chromium driven by playwright-core: log in,
// open the bridges page, open the damaged bridge, see its alarm and its charts drawn (the SVG
// elements, not just the HTML), acknowledge the alarm, log out, and find the pages closed
// again. A screenshot of each step goes to DASHBOARD_SHOTS. Run by crates/web/tests/browser.rs,
// which starts PostgreSQL and the server and seeds the fleet; it reads the settings below from
// the environment. Exits 1 naming the step that failed.
'use strict';

const path = require('path');
const fs = require('fs');
const { chromium } = require(path.join(process.env.DRIVEBY_WEB_NODE_MODULES, 'playwright-core'));

const base = process.env.DASHBOARD_URL;
const user = process.env.DASHBOARD_USER;
const password = process.env.DASHBOARD_PASSWORD;
const bridge = process.env.DASHBOARD_BRIDGE;
const healthy = process.env.DASHBOARD_HEALTHY_BRIDGE;
const shots = process.env.DASHBOARD_SHOTS;
const profile = process.env.DASHBOARD_PROFILE;

function check(cond, what) {
  if (!cond) throw new Error(what);
}

async function main() {
  fs.mkdirSync(shots, { recursive: true });
  // A persistent context on a new empty profile: playwright passes it as --user-data-dir.
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: process.env.DASHBOARD_CHROMIUM || '/usr/bin/chromium',
    headless: true,
    viewport: { width: 1280, height: 900 },
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  let step = 0;
  const shot = async (page, name) => {
    step += 1;
    await page.screenshot({ path: path.join(shots, `${String(step).padStart(2, '0')}-${name}.png`), fullPage: true });
  };
  const violations = [];
  try {
    const page = context.pages()[0] || await context.newPage();
    // Refused by the content security policy: what the page asked for and was not allowed.
    page.on('console', (m) => {
      if (m.type() === 'error' && /Content Security Policy|Refused to/.test(m.text())) violations.push(m.text());
    });

    // Anonymous: the bridges page sends to the login page.
    await page.goto(`${base}/bridges`);
    check(new URL(page.url()).pathname === '/login', `anonymous /bridges ended at ${page.url()}`);
    await shot(page, 'login');

    // A wrong password is refused; the right one opens the bridges page.
    await page.fill('#username', user);
    await page.fill('#password', 'not the password');
    await page.click('#login-submit');
    // The refusal is a new page: wait for it to load rather than count on the old one.
    const refused = await page.locator('#login-error').waitFor({ timeout: 15000 }).then(() => true, () => false);
    check(refused && await page.locator('#login-error').count() === 1, 'a wrong password shows no error');
    await page.fill('#username', user);
    await page.fill('#password', password);
    await page.click('#login-submit');
    await page.waitForURL(`${base}/bridges`);
    await shot(page, 'bridges');
    const rows = await page.locator('#bridges tbody tr').count();
    check(rows === 2, `the bridges table has ${rows} rows, not 2`);
    const first = await page.locator('#bridges tbody tr').first().getAttribute('data-bridge');
    check(first === bridge, `the worst bridge listed first is ${first}, not ${bridge}`);
    const dots = await page.locator('#map circle.bridge').count();
    check(dots === 2, `the map draws ${dots} bridges, not 2`);
    const dotState = await page.locator(`#map circle[data-bridge="${bridge}"]`).getAttribute('data-state');
    check(dotState === 'alarm', `the damaged bridge's map state is ${dotState}`);

    // Filtering by state keeps the damaged bridge only.
    await page.selectOption('#state', 'alarm');
    await page.click('#filter button');
    await page.waitForURL(/state=alarm/);
    const filtered = await page.locator('#bridges tbody tr').count();
    check(filtered === 1, `filtering by alarm leaves ${filtered} rows`);
    await shot(page, 'bridges-filtered');

    // The damaged bridge: its alarm, and its charts drawn.
    await page.click(`#bridges a[href="/bridges/${bridge}"]`);
    await page.waitForURL(`${base}/bridges/${bridge}`);
    check(await page.locator('p.alarm').count() === 1, 'the bridge page shows no open alarm');
    const stat = page.locator('#fleet-statistic polyline.series');
    check(await stat.count() === 1, 'no fleet statistic line');
    const pts = ((await stat.getAttribute('points')) || '').trim().split(/\s+/).filter(Boolean);
    check(pts.length >= 5, `the fleet statistic line has ${pts.length} points`);
    const box = await stat.boundingBox();
    check(box && box.width > 100 && box.height > 10, `the statistic line is not drawn: ${JSON.stringify(box)}`);
    check(await page.locator('#fleet-statistic line.hline[data-name="alarm threshold"]').count() === 1, 'no threshold line');
    const trailers = await page.locator('#indicators polyline.series').count();
    check(trailers === 2, `${trailers} trailer indicator lines, not 2`);
    const colours = await page.locator('#indicators polyline.series').evaluateAll((ls) => ls.map((l) => getComputedStyle(l).stroke));
    check(new Set(colours).size === 2, `the trailers share a colour: ${colours}`);
    for (const chart of ['speeds', 'peak-frequencies']) {
        const lines = await page.locator(`#${chart} polyline.series`).count();
        check(lines === 2, `${lines} trailer lines in #${chart}, not 2`);
    }
    check(await page.locator('#psd polyline.psd').count() === 1, 'no PSD line');
    check(await page.locator('#psd line.peak').count() === 1, 'no peak marked');
    check(await page.locator('#psd polygon.baseline-envelope').count() === 1, 'no baseline envelope');
    await shot(page, 'bridge');

    // A crossing row opens its report.
    await page.locator('#crossings tbody tr a').first().click();
    await page.waitForURL(/\/crossings\/\d+$/);
    check((await page.locator('#report').textContent()).includes(`"bridge_id": "${bridge}"`), 'the crossing page has no report');
    await shot(page, 'crossing');

    // Acknowledge the alarm with a comment; the audit trail keeps who.
    await page.goto(`${base}/alarms`);
    check(await page.locator('section.alarm .unacknowledged').count() === 1, 'the alarm is not shown unacknowledged');
    await page.fill('section.alarm form.ack input[name="comment"]', 'Inspection booked for Monday');
    await page.click('section.alarm form.ack button');
    await page.waitForURL(/\/alarms/);
    const ackText = await page.locator('section.alarm ul.acks').textContent();
    check(ackText.includes(user) && ackText.includes('Inspection booked for Monday'), `acknowledgement not shown: ${ackText}`);
    check(await page.locator('#audit tbody tr').count() === 1, 'the audit trail does not hold the acknowledgement');
    await shot(page, 'alarm-acknowledged');

    await page.goto(`${base}/trailers`);
    check(await page.locator('#trailers tbody tr').count() === 2, 'the trailers page does not list 2 trailers');
    await shot(page, 'trailers');

    // Log out: every page is closed again.
    await page.click('#logout');
    await page.waitForURL(`${base}/login`);
    for (const p of ['/bridges', `/bridges/${bridge}`, '/alarms', '/trailers', `/bridges/${healthy}`]) {
      await page.goto(`${base}${p}`);
      check(new URL(page.url()).pathname === '/login', `after logout ${p} ended at ${page.url()}`);
    }
    const data = await page.request.get(`${base}/bridges/${bridge}/crossings.csv`);
    check(data.status() === 401, `after logout the CSV answers ${data.status()}`);
    await shot(page, 'logged-out');
    check(violations.length === 0, `refused by the CSP: ${violations.join(' | ')}`);
  } finally {
    await context.close();
  }
  console.log(`dashboard browser test: ${step} steps passed`);
}

main().catch((e) => {
  console.error(`dashboard browser test failed: ${e.message}`);
  process.exit(1);
});
