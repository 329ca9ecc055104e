--- The user commands: each one runs one of the server's
--- `workspace/executeCommand` commands (lsp/src/capabilities.rs names them)
--- for the current buffer and echoes what the server answered.
---
--- The server does the work: it keeps the selected trace timestep, computes
--- the repair and the edit of srtr.toml, and sends the edits back through
--- `workspace/applyEdit`, which Neovim applies to the buffers. Nothing here
--- writes a file but `:SrtrGenerate`'s generated files (`codegen-stale`
--- compares the files on disk); `:write` (or `:wall`) saves what the other
--- commands changed.

local M = {}

local srtr = require('srtr')

local function present(value)
  return value ~= nil and value ~= vim.NIL
end

local function echo(message)
  vim.api.nvim_echo({ { 'srtr: ', 'Title' }, { message } }, true, {})
end

local function notify(message, level)
  vim.notify('srtr: ' .. message, level or vim.log.levels.ERROR)
end

--- `client:request` on 0.11, where the dot form is deprecated;
--- `client.request` before.
local function request(client, method, params, handler, buf)
  if vim.fn.has('nvim-0.11') == 1 then
    return client:request(method, params, handler, buf)
  end
  return client.request(method, params, handler, buf)
end

local function request_sync(client, method, params, ms, buf)
  if vim.fn.has('nvim-0.11') == 1 then
    return client:request_sync(method, params, ms, buf)
  end
  return client.request_sync(method, params, ms, buf)
end

--- What the server's commands take to name the machine: the URI of an RSM
--- buffer, or the path of a srtr.toml (the server picks its open machine).
local function subject(buf)
  if vim.bo[buf].filetype == 'rsm' then
    return { uri = vim.uri_from_bufnr(buf) }
  end
  return { project = vim.fn.fnamemodify(vim.api.nvim_buf_get_name(buf), ':p') }
end

local function client_of(buf)
  local client = srtr.clients(buf)[1]
  if client == nil then
    notify('no srtr language server is attached to this buffer; open an .rsm file of the project '
      .. '(or :SrtrRestart)')
  end
  return client
end

--- Runs the server's `command` for `buf` with `extra` merged into the
--- argument object, and calls `on_result` with the answer on success.
function M.execute(buf, command, extra, on_result)
  local client = client_of(buf)
  if client == nil then
    return
  end
  local argument = vim.tbl_extend('force', subject(buf), extra or {})
  local params = { command = command, arguments = { argument } }
  request(client, 'workspace/executeCommand', params, vim.schedule_wrap(function(err, result)
    if err ~= nil then
      notify(tostring(err.message or err), vim.log.levels.WARN)
      return
    end
    if not present(result) then
      notify('the server knows no machine for this buffer; open the .rsm file of its project')
      return
    end
    on_result(result)
  end), buf)
end

local function list_sync(buf)
  local client = srtr.clients(buf)[1]
  if client == nil then
    return nil
  end
  local params = { command = 'srtr.listTimesteps', arguments = { subject(buf) } }
  local answer = request_sync(client, 'workspace/executeCommand', params, 1000, buf)
  return answer and present(answer.result) and answer.result or nil
end

--- Selects `trace` at `t` and echoes the summary of that moment.
function M.select(buf, trace, t, on_done)
  M.execute(buf, 'srtr.selectTimestep', { trace = trace, t = t }, function(status)
    echo(present(status.summary) and status.summary or string.format('%s t=%d selected', trace, t))
    if on_done then
      on_done(status)
    end
  end)
end

--- What a correction of the server's list expects, in words: `KICK`, `not
--- KICK`, `neither KICK nor GOTO` (as the server's summaries say it).
function M.expectation(c)
  if present(c.expect_not) then
    local states = c.expect_not
    if #states == 1 then
      return 'not ' .. states[1]
    end
    return string.format('neither %s nor %s', table.concat(states, ', ', 1, #states - 1),
      states[#states])
  end
  return present(c.expect) and c.expect or '?'
end

--- The picker's entries: the corrections first, then every timestep with
--- its recorded state (or one entry asking for `t` for a trace too long to
--- list).
function M.timestep_items(list, only_trace)
  local items = {}
  local selected = present(list.selected) and list.selected or nil
  local function mark(trace, t)
    return (selected and selected.trace == trace and selected.t == t) and ' (selected)' or ''
  end
  for _, c in ipairs(list.corrections or {}) do
    -- A `time` past the recording names no tick (t is null): its diagnostic says so.
    if (only_trace == nil or c.trace == only_trace) and present(c.t) then
      items[#items + 1] = {
        trace = c.trace,
        t = c.t,
        label = string.format('%s t=%d: %s, expected %s%s%s', c.trace, c.t,
          present(c.state) and c.state or '?', M.expectation(c), mark(c.trace, c.t),
          present(c.note) and ('  — ' .. c.note) or ''),
      }
    end
  end
  for _, trace in ipairs(list.traces or {}) do
    if only_trace == nil or trace.name == only_trace then
      if present(trace.timesteps) then
        for _, step in ipairs(trace.timesteps) do
          items[#items + 1] = {
            trace = trace.name,
            t = step.t,
            label = string.format('%s t=%d: %s%s%s', trace.name, step.t, step.state,
              present(step.time) and string.format(' at %.3f s', step.time) or '',
              mark(trace.name, step.t)),
          }
        end
      elseif present(trace.first) then
        items[#items + 1] = {
          trace = trace.name,
          first = trace.first,
          last = trace.last,
          label = string.format('%s: t=%d…%d (%d timesteps; type t)', trace.name, trace.first,
            trace.last, trace.len),
        }
      end
    end
  end
  return items
end

--- `:SrtrSelectTimestep [trace] [t]`: with both, selects at once; else
--- picks from the server's list with `vim.ui.select`.
function M.select_timestep(buf, trace, t)
  if trace ~= nil and t ~= nil then
    local number = tonumber(t)
    if number == nil or number < 0 or number % 1 ~= 0 then
      notify(string.format('t must be a whole number, not %q', t))
      return
    end
    M.select(buf, trace, number)
    return
  end
  M.execute(buf, 'srtr.listTimesteps', {}, function(list)
    local items = M.timestep_items(list, trace)
    if #items == 0 then
      notify(trace and string.format('the project has no trace %q', trace)
        or 'the project has no traces', vim.log.levels.WARN)
      return
    end
    vim.ui.select(items, {
      prompt = 'Trace timestep',
      kind = 'srtr.timestep',
      format_item = function(item)
        return item.label
      end,
    }, function(item)
      if item == nil then
        return
      end
      if item.t ~= nil then
        M.select(buf, item.trace, item.t)
        return
      end
      vim.ui.input({ prompt = string.format('t in %d…%d: ', item.first, item.last) }, function(text)
        if text ~= nil and text ~= '' then
          M.select_timestep(buf, item.trace, text)
        end
      end)
    end)
  end)
end

--- `:SrtrRepair`: the server repairs the parameters and sends the edit.
function M.repair(buf)
  vim.api.nvim_echo({ { 'srtr: repairing…' } }, false, {})
  M.execute(buf, 'srtr.repair', {}, function(answer)
    if answer.applied then
      echo(answer.summary)
    else
      notify(answer.summary .. ' (Neovim did not apply the edit)', vim.log.levels.WARN)
    end
  end)
end

--- `:SrtrGenerate`: the server writes the files of the project's
--- `[codegen]` as `srtr codegen` does (creating a missing one); the buffers
--- it edited are written, since `codegen-stale` compares the files on disk.
function M.generate(buf)
  M.execute(buf, 'srtr.generateCode', {}, function(answer)
    local files = present(answer.files) and answer.files or {}
    if not answer.applied and #files > 0 then
      notify(answer.summary .. ' (Neovim did not apply the edit)', vim.log.levels.WARN)
      return
    end
    for _, uri in ipairs(files) do
      local generated = vim.uri_to_bufnr(uri)
      if vim.api.nvim_buf_is_loaded(generated) and vim.bo[generated].modified then
        vim.api.nvim_buf_call(generated, function()
          vim.cmd('silent write')
        end)
      end
    end
    echo(answer.summary)
  end)
end

--- `:SrtrAddCorrection[!] [STATE]`: a correction at the selected timestep,
--- "it should have gone to STATE", or with `!` (`not`) "it should not have
--- gone to STATE" (`expect_not`); without STATE, picks one of the
--- machine's states.
function M.add_correction(buf, state, not_state)
  M.execute(buf, 'srtr.listTimesteps', {}, function(list)
    local selected = present(list.selected) and list.selected or nil
    if selected == nil then
      notify('no trace timestep is selected; :SrtrSelectTimestep first')
      return
    end
    local function add(expect)
      local arguments = { expect = expect, expectNot = not_state or nil }
      M.execute(buf, 'srtr.addCorrection', arguments, function(answer)
        if answer.applied then
          echo(string.format('correction at %s t=%d: %s %s (in srtr.toml; :wall saves it)',
            selected.trace, selected.t, not_state and 'not' or 'expect', expect))
        else
          notify('Neovim did not apply the edit of srtr.toml')
        end
      end)
    end
    if state ~= nil then
      add(state)
      return
    end
    local prompt = not_state and 'State it should not have gone to at %s t=%d'
      or 'Expected state at %s t=%d'
    vim.ui.select(list.states or {}, {
      prompt = string.format(prompt, selected.trace, selected.t),
      kind = 'srtr.state',
    }, function(choice)
      if choice ~= nil then
        add(choice)
      end
    end)
  end)
end

--- Asks the server to keep `trace` from `from` to `to` (either may be nil:
--- the trace's end) and echoes what it kept.
local function keep(buf, trace, from, to)
  M.execute(buf, 'srtr.addKeep', { trace = trace, from = from, to = to }, function(answer)
    if answer.applied then
      local stretch = (from == nil and to == nil) and 'every timestep'
        or string.format('t=%s..%s', from or '', to or '')
      echo(string.format('keeping %s %s (in srtr.toml; :wall saves it)', trace, stretch))
    else
      notify('Neovim did not apply the edit of srtr.toml')
    end
  end)
end

--- A whole number from the command line, or nil with a message.
local function timestep(text)
  local number = tonumber(text)
  if number == nil or number < 0 or number % 1 ~= 0 then
    notify(string.format('t must be a whole number, not %q', text))
    return nil
  end
  return number
end

--- `:SrtrKeep [trace [from [to]]]`: keep what a run did (SPEC §4.2,
--- `[[keep]]`). `:SrtrKeep run1` keeps every timestep of run1, `:SrtrKeep
--- run1 10 40` a stretch, `:SrtrKeep run1 10` from 10 to the end. Without
--- arguments it picks from the timestep picker: where the stretch starts
--- (or a whole trace), then where it ends.
function M.keep(buf, trace, from, to)
  if trace ~= nil then
    local first = from and timestep(from)
    local last = to and timestep(to)
    if (from and first == nil) or (to and last == nil) then
      return
    end
    keep(buf, trace, first, last)
    return
  end
  M.execute(buf, 'srtr.listTimesteps', {}, function(list)
    local starts = {}
    for _, t in ipairs(list.traces or {}) do
      starts[#starts + 1] = { trace = t.name, whole = true,
        label = string.format('%s: every timestep', t.name) }
    end
    for _, item in ipairs(M.timestep_items(list)) do
      starts[#starts + 1] = item
    end
    if #starts == 0 then
      notify('the project has no traces', vim.log.levels.WARN)
      return
    end
    local function pick_end(name, first)
      local ends = { { trace = name, label = string.format('%s: to its last timestep', name) } }
      local listed = false
      -- The trace's timesteps from `first` on, without its corrections.
      for _, item in ipairs(M.timestep_items({ traces = list.traces, selected = list.selected }, name)) do
        if item.t ~= nil and item.t >= first then
          listed = true
          ends[#ends + 1] = item
        end
      end
      if not listed then
        vim.ui.input({ prompt = string.format('keep %s from t=%d to t (empty: its end): ', name,
          first) }, function(text)
          if text == nil then
            return
          end
          M.keep(buf, name, tostring(first), text ~= '' and text or nil)
        end)
        return
      end
      vim.ui.select(ends, {
        prompt = string.format('Keep %s from t=%d to', name, first),
        kind = 'srtr.timestep',
        format_item = function(item)
          return item.label
        end,
      }, function(item)
        if item ~= nil then
          keep(buf, name, first, item.t)
        end
      end)
    end
    vim.ui.select(starts, {
      prompt = 'Keep what the robot did: from',
      kind = 'srtr.timestep',
      format_item = function(item)
        return item.label
      end,
    }, function(item)
      if item == nil then
        return
      end
      if item.whole then
        keep(buf, item.trace)
      elseif item.t ~= nil then
        pick_end(item.trace, item.t)
      else
        vim.ui.input({ prompt = string.format('keep %s from t in %d…%d: ', item.trace,
          item.first, item.last) }, function(text)
          local first = text and text ~= '' and timestep(text)
          if first then
            pick_end(item.trace, first)
          end
        end)
      end
    end)
  end)
end

--- The scratch buffer of the residual of the machine in `buf`.
local function scratch_buffer(name)
  for _, b in ipairs(vim.api.nvim_list_bufs()) do
    if vim.api.nvim_buf_get_name(b) == name then
      return b
    end
  end
  local b = vim.api.nvim_create_buf(false, true)
  vim.api.nvim_buf_set_name(b, name)
  vim.bo[b].bufhidden = 'wipe'
  return b
end

--- Shows `text` in the read-only scratch buffer `name` with `filetype`, in
--- a split (`mods` such as `vertical` apply), or in its window if shown.
local function show_scratch(name, text, filetype, mods)
  local scratch = scratch_buffer(name)
  local lines = vim.split(text, '\n', { plain = true })
  if lines[#lines] == '' then
    lines[#lines] = nil
  end
  vim.bo[scratch].modifiable = true
  vim.api.nvim_buf_set_lines(scratch, 0, -1, false, lines)
  vim.bo[scratch].modifiable = false
  vim.bo[scratch].readonly = true
  vim.bo[scratch].modified = false
  if vim.bo[scratch].filetype ~= filetype then
    vim.bo[scratch].filetype = filetype
  end
  local window = vim.fn.bufwinid(scratch)
  if window ~= -1 then
    vim.api.nvim_set_current_win(window)
  else
    vim.cmd(((mods or '') ~= '' and (mods .. ' ') or '') .. 'split')
    vim.api.nvim_win_set_buf(0, scratch)
  end
end

--- `:SrtrShowResidual`: the residual at the selected timestep in a
--- read-only scratch buffer (filetype rsm, so it is highlighted; no server
--- attaches to it).
function M.show_residual(buf, mods)
  M.execute(buf, 'srtr.showResidual', {}, function(answer)
    local source = vim.fn.fnamemodify(vim.api.nvim_buf_get_name(buf), ':t')
    show_scratch('srtr://residual/' .. source, answer.text, 'rsm', mods)
  end)
end

--- Writes `svg` to a file named after `buf`'s machine and `what` in the
--- temporary folder and opens it with the system's viewer; echoes where.
local function open_svg(buf, what, svg)
  local source = vim.fn.fnamemodify(vim.api.nvim_buf_get_name(buf), ':t:r')
  local path = vim.fn.tempname() .. '-' .. source .. '-' .. what .. '.svg'
  local file = io.open(path, 'w')
  if file == nil then
    notify('cannot write ' .. path, vim.log.levels.ERROR)
    return
  end
  file:write(svg)
  file:close()
  if vim.ui.open ~= nil then
    vim.ui.open(path)
  elseif vim.fn.executable('xdg-open') == 1 then
    vim.fn.jobstart({ 'xdg-open', path }, { detach = true })
  end
  echo(what .. ' written to ' .. path)
end

--- `:SrtrGraph [mermaid|svg|dot] [trace]`: the state graph. Mermaid (the
--- default) and DOT go to a scratch buffer; SVG to a file opened with the
--- system's viewer.
function M.graph(buf, format, trace, mods)
  format = format or 'mermaid'
  M.execute(buf, 'srtr.stateGraph', { trace = trace }, function(answer)
    if format == 'svg' then
      open_svg(buf, 'graph', answer.svg)
      return
    end
    local text = format == 'dot' and answer.dot or answer.mermaid
    local source = vim.fn.fnamemodify(vim.api.nvim_buf_get_name(buf), ':t')
    show_scratch('srtr://graph/' .. source, text, format == 'dot' and 'dot' or 'mermaid', mods)
  end)
end

--- `:SrtrTimeline [repaired] [trace]`: the trace's timeline as SVG, opened
--- with the system's viewer; `repaired` runs the repair and shows before
--- and after it.
function M.timeline(buf, repaired, trace)
  M.execute(buf, 'srtr.timeline', { trace = trace, repaired = repaired }, function(answer)
    open_svg(buf, 'timeline', answer.svg)
  end)
end

--- Completion of `:SrtrSelectTimestep`: trace names, then that trace's t.
local function complete_timestep(lead, line)
  local list = list_sync(vim.api.nvim_get_current_buf())
  if list == nil then
    return {}
  end
  local words = vim.split(line, '%s+', { trimempty = false })
  local out = {}
  if #words <= 2 then
    for _, trace in ipairs(list.traces) do
      out[#out + 1] = trace.name
    end
  else
    for _, item in ipairs(M.timestep_items(list, words[2])) do
      if item.t ~= nil and not vim.tbl_contains(out, tostring(item.t)) then
        out[#out + 1] = tostring(item.t)
      end
    end
  end
  return vim.tbl_filter(function(word)
    return vim.startswith(word, lead)
  end, out)
end

local function complete_state(lead)
  local list = list_sync(vim.api.nvim_get_current_buf())
  return vim.tbl_filter(function(state)
    return vim.startswith(state, lead)
  end, list and list.states or {})
end

--- Argument `i` of a user command; Neovim 0.7 gives `{ "" }` for no
--- argument with `nargs = "?"`.
local function argument(opts, i)
  local value = opts.fargs[i]
  return value ~= '' and value or nil
end

function M.setup()
  local command = vim.api.nvim_create_user_command
  command('SrtrSelectTimestep', function(opts)
    M.select_timestep(vim.api.nvim_get_current_buf(), argument(opts, 1), argument(opts, 2))
  end, {
    nargs = '*',
    complete = complete_timestep,
    desc = 'srtr: select the trace timestep of hovers, hints and lenses',
  })
  command('SrtrRepair', function()
    M.repair(vim.api.nvim_get_current_buf())
  end, { nargs = 0, desc = 'srtr: repair the parameters from the corrections' })
  command('SrtrGenerate', function()
    M.generate(vim.api.nvim_get_current_buf())
  end, { nargs = 0, desc = "srtr: write the files of the project's [codegen] from the machine" })
  command('SrtrAddCorrection', function(opts)
    M.add_correction(vim.api.nvim_get_current_buf(), argument(opts, 1), opts.bang)
  end, {
    nargs = '?',
    bang = true,
    complete = complete_state,
    desc = 'srtr: add a correction at the selected timestep (with !: it should not have gone there)',
  })
  command('SrtrKeep', function(opts)
    M.keep(vim.api.nvim_get_current_buf(), argument(opts, 1), argument(opts, 2), argument(opts, 3))
  end, {
    nargs = '*',
    complete = complete_timestep,
    desc = 'srtr: keep what a trace, or a stretch of it, did',
  })
  command('SrtrShowResidual', function(opts)
    M.show_residual(vim.api.nvim_get_current_buf(), opts.mods)
  end, { nargs = 0, desc = 'srtr: show the residual at the selected timestep' })
  command('SrtrGraph', function(opts)
    local format, trace = argument(opts, 1), argument(opts, 2)
    if format ~= nil and not vim.tbl_contains({ 'mermaid', 'svg', 'dot' }, format) then
      format, trace = nil, format
    end
    M.graph(vim.api.nvim_get_current_buf(), format, trace, opts.mods)
  end, {
    nargs = '*',
    complete = function()
      return { 'mermaid', 'svg', 'dot' }
    end,
    desc = 'srtr: show the state graph (mermaid text, or svg in the system viewer)',
  })
  command('SrtrTimeline', function(opts)
    local first, second = argument(opts, 1), argument(opts, 2)
    local repaired = first == 'repaired'
    M.timeline(vim.api.nvim_get_current_buf(), repaired, repaired and second or first)
  end, {
    nargs = '*',
    complete = function()
      return { 'repaired' }
    end,
    desc = 'srtr: show a trace timeline as svg (before and after a repair with `repaired`)',
  })
  command('SrtrRestart', function()
    srtr.restart(function(started)
      echo(string.format('restarted (%d server%s)', #started, #started == 1 and '' or 's'))
    end)
  end, { nargs = 0, desc = 'srtr: restart the language server' })
end

return M
