// Start a run (the form comes from GET /api/v1/variants) and watch its job.
import {getJson, postJson, errorText, ApiError} from './api.js';
import {h, mount, errorBox, fmt, go} from './ui.js';

function optionInput(opt) {
  const id = `opt-${opt.name}`;
  const common = {id, name: opt.name, dataset: {option: opt.name, type: opt.type}};
  let input;
  if (opt.type === 'boolean') {
    input = h('input', Object.assign({type: 'checkbox', checked: opt.default === true}, common));
  } else if (opt.choices && opt.choices.length) {
    input = h('select', common, opt.choices.map((c) =>
      h('option', {value: c, selected: c === opt.default}, c)));
  } else if (opt.type === 'number' || opt.type === 'integer') {
    input = h('input', Object.assign({type: 'number', value: opt.default,
      step: opt.type === 'integer' ? 1 : 'any',
      min: opt.min ?? undefined, max: opt.max ?? undefined}, common));
  } else {
    input = h('input', Object.assign({type: 'text', value: opt.default ?? ''}, common));
  }
  const range = (opt.min !== null && opt.min !== undefined && opt.max !== null &&
                 opt.max !== undefined && opt.type !== 'boolean' && !(opt.choices || []).length)
    ? ` (${opt.min} to ${opt.max})` : '';
  return h('div', {class: 'field', dataset: {field: `options.${opt.name}`}},
    h('label', {for: id}, opt.name, h('span', {class: 'muted'}, range)),
    input,
    h('small', {class: 'help'}, opt.description || ''),
    h('small', {class: 'field-error'}));
}

function readOption(input, opt) {
  if (opt.type === 'boolean') return input.checked;
  if (opt.type === 'number' || opt.type === 'integer') {
    if (input.value.trim() === '') return undefined;
    return Number(input.value);
  }
  return input.value;
}

export async function newRunPage(params, signal) {
  mount(h('h1', {}, 'Start a run'), h('p', {class: 'muted'}, 'Loading…'));
  let variants, surveys;
  try {
    [variants, surveys] = await Promise.all([
      getJson('/api/v1/variants', {signal}),
      getJson('/api/v1/surveys?limit=200', {signal}),
    ]);
  } catch (e) {
    return mount(h('h1', {}, 'Start a run'), errorBox(e, 'load the variants'));
  }
  if (!surveys.surveys.length) {
    return mount(h('h1', {}, 'Start a run'), h('p', {class: 'empty'}, 'No surveys to run on yet.'));
  }
  const surveySelect = h('select', {id: 'run-survey', name: 'survey_id'},
    surveys.surveys.map((s) => h('option', {value: s.id, selected: s.id === params.get('survey')}, s.id)));
  const variantSelect = h('select', {id: 'run-variant', name: 'variant'},
    variants.variants.map((v) => h('option', {value: v.name, selected: v.name === params.get('variant')},
                                   v.name)));
  const seed = h('input', {type: 'number', id: 'run-seed', name: 'seed', value: 0, min: 0, step: 1});
  const optionsBox = h('div', {class: 'options', id: 'run-options'});
  const description = h('p', {class: 'muted', id: 'variant-description'});
  const status = h('div', {id: 'run-status', 'aria-live': 'polite'});
  const current = () => variants.variants.find((v) => v.name === variantSelect.value);
  const showOptions = () => {
    const v = current();
    description.textContent = v ? v.description : '';
    optionsBox.replaceChildren(...(v ? v.options.map(optionInput) : []));
  };
  variantSelect.addEventListener('change', showOptions);
  const form = h('form', {class: 'card', id: 'run-form', novalidate: true},
    h('div', {class: 'grid2'},
      h('div', {class: 'field'}, h('label', {for: 'run-survey'}, 'Survey'), surveySelect),
      h('div', {class: 'field'}, h('label', {for: 'run-variant'}, 'Variant'), variantSelect)),
    description,
    h('h2', {}, 'Options'), optionsBox,
    h('div', {class: 'field', dataset: {field: 'seed'}}, h('label', {for: 'run-seed'}, 'Seed'), seed,
      h('small', {class: 'help'}, 'Randomised stages draw from it: the same survey, options and ' +
        'seed give the same result.'), h('small', {class: 'field-error'})),
    h('div', {class: 'actions'}, h('button', {type: 'submit', class: 'primary', id: 'run-submit'},
                                   'Start the run')),
    status);
  form.addEventListener('submit', async (ev) => {
    ev.preventDefault();
    for (const f of form.querySelectorAll('.field')) {
      f.classList.remove('invalid');
      const fe = f.querySelector('.field-error');
      if (fe) fe.textContent = '';
    }
    const v = current();
    const options = {};
    for (const opt of v.options) {
      const input = form.querySelector(`[data-option="${CSS.escape(opt.name)}"]`);
      const value = readOption(input, opt);
      if (value !== undefined && JSON.stringify(value) !== JSON.stringify(opt.default)) {
        options[opt.name] = value;
      }
    }
    const body = {survey_id: surveySelect.value, variant: v.name, options,
                  seed: Number(seed.value || 0)};
    status.replaceChildren(h('p', {class: 'muted'}, 'Submitting…'));
    try {
      const run = await postJson('/api/v1/runs', body);
      go(`#/jobs/${run.job_id}?run=${run.id}&survey=${encodeURIComponent(body.survey_id)}`);
    } catch (e) {
      const field = e instanceof ApiError && e.details ? e.details.field : null;
      const box = field && form.querySelector(`[data-field="${CSS.escape(field)}"]`);
      if (box) {
        box.classList.add('invalid');
        box.querySelector('.field-error').textContent = e.message;
      }
      status.replaceChildren(errorBox(e, 'start the run'));
    }
  });
  mount(h('h1', {}, 'Start a run'), form);
  showOptions();
}

export async function jobPage(id, params, signal, onLeave) {
  const runId = params.get('run');
  const survey = params.get('survey');
  const bar = h('progress', {max: 1, value: 0, id: 'job-progress'});
  const state = h('strong', {id: 'job-state'}, '…');
  const stage = h('span', {class: 'muted', id: 'job-stage'});
  const result = h('div', {id: 'job-result'});
  mount(h('h1', {}, `Job ${id}`, runId ? ` (run #${runId})` : ''),
        h('section', {class: 'card'}, h('p', {}, 'State: ', state, ' ', stage), bar, result));
  let timer = null;
  onLeave(() => clearTimeout(timer));
  const poll = async () => {
    let job;
    try {
      job = await getJson(`/api/v1/jobs/${encodeURIComponent(id)}`, {signal});
    } catch (e) {
      if (e.name === 'AbortError') return;
      result.replaceChildren(errorBox(e, 'read the job'));
      timer = setTimeout(poll, 2000);
      return;
    }
    state.textContent = job.state;
    bar.value = job.progress || 0;
    stage.textContent = job.stage ? `— ${job.stage} (${Math.round(100 * (job.progress || 0))} %)` : '';
    if (job.state === 'queued' || job.state === 'running') {
      timer = setTimeout(poll, 500);
      return;
    }
    document.getElementById('main').dataset.jobState = job.state;
    if (job.state === 'done') {
      result.replaceChildren(h('p', {}, 'Finished. ',
        survey && runId ? h('a', {href: `#/compare?survey=${encodeURIComponent(survey)}&runs=${runId}`,
                                  id: 'job-compare'}, 'See the run on the map') : null));
    } else {
      result.replaceChildren(h('div', {class: 'error-box'},
        `The job ended ${job.state}`, job.error ? `: ${job.error.message}` : '.'));
    }
  };
  poll();
}

export {fmt, errorText};
