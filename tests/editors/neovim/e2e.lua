-- End-to-end test of the Neovim plugin (editors/neovim) and `srtr lsp` in a
-- real Neovim (tests/neovim.rs runs it). Works with Neovim 0.7.2 (Debian
-- 12's package), where the plugin starts the client with
-- vim.lsp.start_client and buf_attach_client, and 0.11, where it uses
-- vim.lsp.start.
--
--   SRTR_BIN=target/debug/srtr SRTR_E2E_DIR=<copy of samples/fig3> \
--   SRTR_E2E_PLUGIN=editors/neovim SRTR_E2E_LOG=<log file> \
--   nvim --headless -u NONE -i NONE -n -c 'luafile tests/editors/neovim/e2e.lua'
--
-- It puts the plugin on the runtimepath, calls require("srtr").setup(), and
-- `:edit`s attacker.rsm: filetype detection starts the server. It waits
-- for the published diagnostics, breaks a name and undoes it, formats a
-- messy line, hovers the
-- residual, repairs (the code action, or :SrtrRepair) and writes the file;
-- selects run1 t=2 and adds a correction there (:SrtrSelectTimestep,
-- :SrtrAddCorrection, with arguments or through vim.ui.select), writes
-- srtr.toml, shows the residual, restarts the server and shuts it down. The
-- Rust side then checks both files on disk.
--
-- Switches (environment):
--   SRTR_E2E_SEMANTIC_TOKENS=1  (Neovim >= 0.9) the repairability modifiers
--     of the client-side semantic tokens, the plugin's highlight groups and
--     the inlay hints;
--   SRTR_E2E_RESOLVE=0  the client announces no codeAction resolveSupport
--     (through setup's capabilities), so the server must put the repair's
--     edit in the action itself;
--   SRTR_E2E_REPAIR=command  repair with :SrtrRepair (workspace/applyEdit)
--     rather than by applying the code action;
--   SRTR_E2E_PICK=1  run :SrtrSelectTimestep and :SrtrAddCorrection without
--     arguments, choosing in a stand-in for vim.ui.select;
--   SRTR_E2E_PARSER=<folder with parser/rsm.so>  (Neovim 0.11) the
--     tree-sitter parser of grammar/ with the plugin's queries/rsm.
--
-- support.lua has the log (every step one JSON line in SRTR_E2E_LOG), the
-- watchdog and the checks.

local bin = assert(os.getenv('SRTR_BIN'), 'SRTR_BIN: the srtr binary')
local dir = assert(os.getenv('SRTR_E2E_DIR'), 'SRTR_E2E_DIR: a copy of samples/fig3')
local plugin = assert(os.getenv('SRTR_E2E_PLUGIN'), 'SRTR_E2E_PLUGIN: editors/neovim')
local check_tokens = os.getenv('SRTR_E2E_SEMANTIC_TOKENS') == '1'
local announce_resolve = os.getenv('SRTR_E2E_RESOLVE') ~= '0'
local repair_by_command = os.getenv('SRTR_E2E_REPAIR') == 'command'
local pick = os.getenv('SRTR_E2E_PICK') == '1'
local parser_dir = os.getenv('SRTR_E2E_PARSER')

local t = dofile(vim.fn.fnamemodify(debug.getinfo(1, 'S').source:sub(2), ':h') .. '/support.lua')
local log, check, wait_for, request = t.log, t.check, t.wait_for, t.request
local codes, has, find, messages = t.codes, t.has, t.find, t.messages
local wait_for_message, buffer_named, hover_markdown = t.wait_for_message, t.buffer_named, t.hover_markdown
local published, progress = t.published, t.progress
local WAIT_MS, REPAIR_MS = t.WAIT_MS, t.REPAIR_MS

-- nvim-lspconfig's registration, against a stand-in for lspconfig: the
-- module fails with a clear message without lspconfig, and registers
-- `configs.srtr` with it.
local function check_lspconfig(machine_path)
  local ok, err = pcall(require, 'srtr.lspconfig')
  check(not ok and tostring(err):find('nvim-lspconfig is not installed', 1, true) ~= nil,
    'srtr.lspconfig without lspconfig says so', err)
  -- Lua 5.1 remembers the failed load; forget it.
  package.loaded['srtr.lspconfig'] = nil
  local configs = {}
  package.preload['lspconfig.configs'] = function()
    return configs
  end
  package.preload['lspconfig.util'] = function()
    return {
      root_pattern = function(...)
        local markers = { ... }
        return function(path)
          return require('srtr').root_dir(path, markers)
        end
      end,
    }
  end
  local registered = require('srtr.lspconfig')
  check(registered == configs.srtr, 'srtr.lspconfig registers configs.srtr', configs)
  local default = registered.default_config
  check(vim.deep_equal(default.cmd, { 'srtr', 'lsp' }) and vim.deep_equal(default.filetypes, { 'rsm' }),
    'the lspconfig default config', default)
  check(default.root_dir(machine_path) == dir, 'lspconfig finds the root by srtr.toml',
    default.root_dir(machine_path))
  for _, name in ipairs({ 'lspconfig.configs', 'lspconfig.util', 'srtr.lspconfig' }) do
    package.preload[name] = nil
    package.loaded[name] = nil
  end
  log('lspconfig', 'registered')
end

-- doc/srtr.txt builds its tags (in a copy: plugin managers write doc/tags
-- next to it), with one for every command and for setup.
local function check_help()
  local copy = vim.fn.tempname()
  vim.fn.mkdir(copy .. '/doc', 'p')
  vim.fn.writefile(vim.fn.readfile(plugin .. '/doc/srtr.txt'), copy .. '/doc/srtr.txt')
  vim.cmd('helptags ' .. vim.fn.fnameescape(copy .. '/doc'))
  local tags = {}
  for _, line in ipairs(vim.fn.readfile(copy .. '/doc/tags')) do
    tags[#tags + 1] = vim.split(line, '\t', { plain = true })[1]
  end
  for _, tag in ipairs({ 'srtr.txt', 'srtr.setup()', 'srtr-lspconfig', 'srtr-treesitter',
      'srtr-highlights', ':SrtrSelectTimestep', ':SrtrRepair', ':SrtrAddCorrection', ':SrtrKeep',
      ':SrtrShowResidual', ':SrtrGraph', ':SrtrTimeline', ':SrtrGenerate', ':SrtrRestart',
      'SrtrRepairable',
      'SrtrUnrepairable' }) do
    check(has(tags, tag), 'doc/srtr.txt has the tag ' .. tag, tags)
  end
  log('help tags', #tags)
end

local function main()
  -- Every RPC message goes to the client's log (printed on failure).
  vim.lsp.set_log_level('debug')
  log('nvim', {
    version = vim.version(),
    semantic_tokens = check_tokens,
    resolve = announce_resolve,
    repair = repair_by_command and 'command' or 'action',
    pick = pick,
    parser = parser_dir,
    lsp_log = vim.lsp.get_log_path(),
  })
  local machine_path = dir .. '/attacker.rsm'
  local project_path = dir .. '/srtr.toml'
  local project_uri = vim.uri_from_fname(project_path)

  -- 0. The plugin, as a user's config loads it (`-u NONE` turned filetype
  -- detection off; a user's Neovim has it on).
  vim.opt.rtp:prepend(plugin)
  vim.cmd('filetype plugin on')
  if check_tokens then
    -- A user's own look for unrepairable parameters, defined before setup,
    -- wins over the plugin's default.
    vim.api.nvim_set_hl(0, 'SrtrUnrepairable', { bold = true })
  end
  local capabilities = nil
  if not announce_resolve then
    capabilities = vim.lsp.protocol.make_client_capabilities()
    capabilities.textDocument.codeAction.resolveSupport = nil
  end
  local attached = {}
  local exits = {}
  require('srtr').setup({
    cmd = { bin, 'lsp' },
    capabilities = capabilities,
    on_attach = function(client, bufnr)
      attached[#attached + 1] = { client = client.id, buf = bufnr }
    end,
    on_exit = function(code, signal, client_id)
      exits[client_id] = { code = code, signal = signal }
    end,
  })
  check(vim.fn.exists(':SrtrSelectTimestep') == 2 and vim.fn.exists(':SrtrRepair') == 2
      and vim.fn.exists(':SrtrAddCorrection') == 2 and vim.fn.exists(':SrtrShowResidual') == 2
      and vim.fn.exists(':SrtrRestart') == 2 and vim.fn.exists(':SrtrGraph') == 2
      and vim.fn.exists(':SrtrTimeline') == 2 and vim.fn.exists(':SrtrGenerate') == 2,
    'setup defines the commands')
  check_lspconfig(machine_path)
  check_help()

  vim.cmd('edit attacker.rsm')
  local buf = vim.api.nvim_get_current_buf()
  check(vim.api.nvim_buf_get_name(buf) == machine_path, 'the buffer is attacker.rsm',
    vim.api.nvim_buf_get_name(buf))
  check(vim.bo[buf].filetype == 'rsm', 'ftdetect/rsm.vim sets filetype rsm', vim.bo[buf].filetype)
  check(vim.bo[buf].commentstring == '// %s', 'ftplugin/rsm.vim sets commentstring',
    vim.bo[buf].commentstring)
  local machine_uri = vim.uri_from_bufnr(buf)
  local original = vim.api.nvim_buf_get_lines(buf, 0, -1, true)

  wait_for('the plugin to start and attach the server', function()
    return #attached > 0
  end)
  local client_id = attached[1].client
  check(attached[1].buf == buf, 'on_attach gets the buffer', attached)
  wait_for('the server to initialize', function()
    local client = vim.lsp.get_client_by_id(client_id)
    return client ~= nil and client.initialized
  end)
  local client = vim.lsp.get_client_by_id(client_id)
  check(client.name == 'srtr', 'the client is named srtr', client.name)
  check(client.config.root_dir == dir, 'the root is the folder of srtr.toml', client.config.root_dir)
  log('initialized', {
    start = vim.lsp.start and 'vim.lsp.start' or 'vim.lsp.start_client',
    server_capabilities = client.server_capabilities or client.resolved_capabilities,
    offset_encoding = client.offset_encoding,
    code_action_client = client.config.capabilities
      and client.config.capabilities.textDocument.codeAction,
  })

  -- 1. The sample's diagnostics: one note on viewAng, no errors.
  wait_for('diagnostics of attacker.rsm', function()
    return published[machine_uri] ~= nil
  end)
  local initial = published[machine_uri]
  check(vim.deep_equal(codes(initial), { 'unrepairable-parameter' }),
    'attacker.rsm: expected only unrepairable-parameter', initial)
  local note = initial.diagnostics[1]
  check(note.severity == 3, 'unrepairable-parameter is information', note)
  check(note.range.start.line == find(buf, 'param viewAng').line,
    'unrepairable-parameter is on the line of viewAng', note)
  local shown = vim.diagnostic.get(buf)
  check(#shown == 1 and shown[1].severity == vim.diagnostic.severity.INFO,
    'vim.diagnostic shows the note', shown)

  -- 2. The project file's diagnostic, for srtr.toml's URI (not open here).
  wait_for('diagnostics of srtr.toml', function()
    return published[project_uri] ~= nil
  end)
  local project = published[project_uri]
  check(vim.deep_equal(codes(project), { 'violated-correction' }),
    'srtr.toml: expected violated-correction', project)
  local message = project.diagnostics[1].message
  check(vim.startswith(message,
      'correction violated: at run1 t=5 the machine returns `GOTO`, not `KICK`'),
    'the violated-correction message', message)

  -- 3. Break `maxDist &&` into `maxDis &&`: an unknown-name error comes.
  local use = find(buf, 'maxDist &&')
  vim.api.nvim_buf_set_text(buf, use.line, use.character, use.line, use.character + #'maxDist',
    { 'maxDis' })
  wait_for('an unknown-name error', function()
    return has(codes(published[machine_uri], 1), 'unknown-name')
  end)
  local error_diag
  for _, d in ipairs(published[machine_uri].diagnostics) do
    if d.code == 'unknown-name' then
      error_diag = d
    end
  end
  check(vim.startswith(error_diag.message, 'unknown name `maxDis`'), 'the unknown-name message',
    error_diag)
  check(vim.deep_equal(error_diag.range.start, use), 'the error is at the misspelt name',
    error_diag)
  wait_for('vim.diagnostic to show the error', function()
    return #vim.diagnostic.get(buf, { severity = vim.diagnostic.severity.ERROR }) == 1
  end)

  -- Undo: the text is back and the error goes.
  vim.cmd('silent undo')
  check(vim.deep_equal(vim.api.nvim_buf_get_lines(buf, 0, -1, true), original),
    'undo restores the text')
  wait_for('the error to go', function()
    local now = published[machine_uri]
    return #codes(now, 1) == 0 and vim.deep_equal(codes(now), { 'unrepairable-parameter' })
  end)
  wait_for('vim.diagnostic to drop the error', function()
    return #vim.diagnostic.get(buf, { severity = vim.diagnostic.severity.ERROR }) == 0
  end)
  -- The project's correction is evaluated again on the valid machine.
  wait_for('the violated correction to come back', function()
    return vim.deep_equal(codes(published[project_uri]), { 'violated-correction' })
  end)

  -- Formatting: a line made messy comes back canonical. Neovim 0.11 formats
  -- through the registration the server sends a client that can take one
  -- (machines only); 0.7 through the static capability.
  local kick = find(buf, 'param kickTimeout = 2;')
  vim.api.nvim_buf_set_lines(buf, kick.line, kick.line + 1, true, { 'param   kickTimeout=2 ;' })
  if vim.lsp.buf.format then
    vim.lsp.buf.format({ bufnr = buf, timeout_ms = WAIT_MS })
  else
    vim.lsp.buf.formatting_sync(nil, WAIT_MS)
  end
  check(vim.deep_equal(vim.api.nvim_buf_get_lines(buf, 0, -1, true), original),
    'formatting gives back the canonical text',
    vim.api.nvim_buf_get_lines(buf, kick.line, kick.line + 1, true))

  -- 4. Hover inside the transition: the residual at the selected timestep.
  local markdown = hover_markdown(buf, machine_uri)
  check(markdown:find('run1 t=5: GOTO → GOTO, expected KICK ✗', 1, true) ~= nil,
    'the hover names the timestep and the violated correction', markdown)
  check(markdown:find('Residual', 1, true) ~= nil, 'the hover shows the residual', markdown)
  check(markdown:find('40 < maxDist * 0.49999999999999994', 1, true) ~= nil,
    'the residual keeps maxDist symbolic', markdown)

  -- 5. Semantic tokens, the plugin's highlight groups and inlay hints in
  -- the client (Neovim >= 0.9 only).
  if check_tokens then
    local st = vim.lsp.semantic_tokens
    check(st ~= nil and st.get_at_pos ~= nil, 'this Neovim has vim.lsp.semantic_tokens')
    -- Tokens of an older version (the broken text of step 3, where no
    -- parameter is analysed) may still be shown: wait for the ones that
    -- say what is expected, for at most WAIT_MS.
    local function tokens_at(needle, expected)
      local pos = find(buf, needle)
      local found
      local ok = vim.wait(WAIT_MS, function()
        local tokens = st.get_at_pos(buf, pos.line, pos.character)
        found = tokens and tokens[1]
        return found ~= nil and expected(found.modifiers or {})
      end, 20)
      log('semantic tokens', { needle = needle, tokens = found })
      return ok, found and found.modifiers
    end
    local ok, declared = tokens_at('maxDist = 80', function(m)
      return m.repairable and not m.unrepairable
    end)
    check(ok, 'maxDist is repairable', declared)
    local used
    ok, used = tokens_at('maxDist &&', function(m)
      return m.repairable
    end)
    check(ok, 'every use of maxDist is repairable', used)
    local view
    ok, view = tokens_at('viewAng = ', function(m)
      return m.unrepairable and not m.repairable
    end)
    check(ok, 'viewAng is unrepairable', view)

    -- The client marks the tokens as the window is drawn. The extmarks use
    -- the `.rsm` groups, which resolve to the plugin's defaults (or the
    -- user's own).
    wait_for('the tokens to be drawn', function()
      vim.cmd('redraw!')
      local tokens = st.get_at_pos(buf, find(buf, 'maxDist = 80').line, 8)
      return tokens ~= nil and tokens[1] ~= nil and tokens[1].marked
    end)
    local function groups_at(needle)
      local pos = find(buf, needle)
      local out = {}
      for _, entry in ipairs(vim.inspect_pos(buf, pos.line, pos.character).semantic_tokens) do
        out[entry.opts.hl_group] = entry.opts.hl_group_link
      end
      log('highlight groups', { needle = needle, groups = out })
      return out
    end
    local at_max = groups_at('maxDist = 80')
    check(at_max['@lsp.mod.repairable.rsm'] == 'SrtrRepairable'
      and at_max['@lsp.typemod.parameter.repairable.rsm'] == 'SrtrRepairable',
      'maxDist is drawn with SrtrRepairable', at_max)
    local at_view = groups_at('viewAng = ')
    check(at_view['@lsp.mod.unrepairable.rsm'] == 'SrtrUnrepairable', 'viewAng is drawn with SrtrUnrepairable',
      at_view)
    local repairable = vim.api.nvim_get_hl(0, { name = 'SrtrRepairable' })
    check(repairable.underline and repairable.fg ~= nil, 'SrtrRepairable: underlined and coloured',
      repairable)
    local kept = vim.api.nvim_get_hl(0, { name = 'SrtrUnrepairable' })
    check(kept.bold and not kept.italic, "the user's SrtrUnrepairable is kept", kept)
    -- A colourscheme clears every group; the plugin's defaults come back.
    vim.cmd('colorscheme default')
    local unrepairable = vim.api.nvim_get_hl(0, { name = 'SrtrUnrepairable' })
    check(unrepairable.italic and not unrepairable.bold, 'SrtrUnrepairable after :colorscheme',
      unrepairable)
    check(vim.api.nvim_get_hl(0, { name = '@lsp.mod.repairable' }).link == 'SrtrRepairable',
      '@lsp.mod.repairable links to SrtrRepairable after :colorscheme')

    -- Inlay hints: the values of the lets at run1 t=5.
    vim.lsp.inlay_hint.enable(true, { bufnr = buf })
    local hint_line = find(buf, 'let relLoc').line
    local labels = {}
    wait_for('the inlay hint of relLoc', function()
      labels = {}
      for _, item in ipairs(vim.lsp.inlay_hint.get({ bufnr = buf })) do
        local label = item.inlay_hint.label
        if type(label) == 'table' then
          local parts = {}
          for _, part in ipairs(label) do
            parts[#parts + 1] = part.value
          end
          label = table.concat(parts)
        end
        labels[#labels + 1] = { line = item.inlay_hint.position.line, label = label }
      end
      for _, hint in ipairs(labels) do
        if hint.line == hint_line and hint.label:find('relLoc = (30, 40)', 1, true) then
          return true
        end
      end
      return false
    end)
    log('inlay hints', labels)

    -- Neovim 0.11's own configuration file for vim.lsp.enable("srtr").
    local native = vim.lsp.config and vim.lsp.config.srtr
    check(native ~= nil and vim.deep_equal(native.cmd, { 'srtr', 'lsp' })
        and vim.deep_equal(native.filetypes, { 'rsm' }),
      'lsp/srtr.lua configures vim.lsp.config.srtr', native)
  end

  -- 6. The tree-sitter parser of grammar/ and the plugin's queries.
  if parser_dir ~= nil then
    vim.opt.rtp:append(parser_dir)
    vim.treesitter.language.add('rsm')
    for _, kind in ipairs({ 'highlights', 'locals', 'tags' }) do
      check(vim.treesitter.query.get('rsm', kind) ~= nil, 'queries/rsm/' .. kind .. '.scm parses')
    end
    vim.treesitter.start(buf, 'rsm')
    vim.treesitter.get_parser(buf, 'rsm'):parse()
    local function captures_at(needle, shift)
      local pos = find(buf, needle, shift)
      local names = {}
      for _, capture in ipairs(vim.treesitter.get_captures_at_pos(buf, pos.line, pos.character)) do
        names[#names + 1] = capture.capture
      end
      log('captures', { needle = needle, captures = names })
      return names
    end
    check(has(captures_at('machine Attacker'), 'keyword'), 'machine is a keyword')
    check(has(captures_at('Attacker {'), 'module'), 'the machine name is a module')
    check(has(captures_at('maxDist = 80'), 'variable.parameter'), 'maxDist is a parameter')
    check(has(captures_at('KICK, END'), 'constant'), 'KICK is a constant')
    check(has(captures_at('/// Largest'), 'comment.documentation'), 'a doc comment')
    check(has(captures_at('sin(viewAng)'), 'function.builtin'), 'sin is a builtin')
  end

  -- 7. The repair: the code action at the transition, or :SrtrRepair.
  local repair = t.code_action(buf, machine_uri, 'transition', 'Repair parameters from 1 correction')
  check(repair.kind == 'refactor.rewrite.repair', 'the repair action kind', repair)
  -- The server computes the edit only when resolved for a client that
  -- announces resolveSupport for `edit` (Neovim 0.7.2 and 0.11 do), and at
  -- once for any other client.
  local resolve_support = client.config.capabilities
    and client.config.capabilities.textDocument.codeAction.resolveSupport
  if resolve_support == nil and announce_resolve then
    resolve_support = vim.lsp.protocol.make_client_capabilities().textDocument.codeAction.resolveSupport
  end
  local resolves = resolve_support ~= nil
    and vim.tbl_contains(resolve_support.properties or {}, 'edit')
  check(resolves == announce_resolve, 'the client announces resolveSupport as set up', resolve_support)
  local path
  if resolves then
    check(repair.edit == nil, 'the edit waits for codeAction/resolve', repair)
    path = 'resolved'
  else
    check(repair.edit ~= nil, 'without resolveSupport the action carries its edit', repair)
    path = 'inline'
  end

  published[project_uri] = nil
  published[machine_uri] = nil
  if repair_by_command then
    path = path .. ', then :SrtrRepair'
    vim.cmd('SrtrRepair')
    wait_for_message('srtr: maxDist 80 → 80.0', REPAIR_MS)
    wait_for_message('; 1 of 1 corrections hold')
  else
    if resolves then
      repair = request(buf, 'codeAction/resolve', repair, REPAIR_MS)
      check(repair ~= nil and repair.edit ~= nil, 'codeAction/resolve gives the edit', repair)
    end
    vim.lsp.util.apply_workspace_edit(repair.edit, 'utf-16')
  end
  if resolves or repair_by_command then
    -- The repair ran now, with progress.
    wait_for('the repair progress to end', function()
      return progress[1] == 'begin' and progress[#progress] == 'end'
    end)
  end
  log('repair', { path = path, resolve_support = resolve_support, edit = repair.edit })
  local after = vim.api.nvim_buf_get_lines(buf, 0, -1, true)
  local changed = {}
  for i = 1, math.max(#after, #original) do
    if after[i] ~= original[i] then
      changed[#changed + 1] = { line = i, before = original[i], after = after[i] }
    end
  end
  log('edited lines', changed)
  check(#changed == 1 and vim.startswith(changed[1].after, '  param maxDist = 80.'),
    'the edit changes only the maxDist line', changed)
  check(vim.bo[buf].modified, 'the repair is in the buffer, not yet written')
  vim.cmd('silent write')
  check(not vim.bo[buf].modified, 'the buffer is written')

  -- The repaired machine satisfies the correction: its diagnostic goes, and
  -- the machine keeps only its note.
  wait_for('the violated correction to go', function()
    local now = published[project_uri]
    return now ~= nil and #now.diagnostics == 0
  end)
  wait_for('the diagnostics of the repaired machine', function()
    return published[machine_uri] ~= nil
  end)
  check(vim.deep_equal(codes(published[machine_uri]), { 'unrepairable-parameter' }),
    'the repaired machine has only its note', published[machine_uri])

  -- 8. Completion of the commands' arguments, from the server's lists.
  local traces = vim.fn.getcompletion('SrtrSelectTimestep ', 'cmdline')
  check(vim.deep_equal(traces, { 'run1' }), 'the traces complete', traces)
  local steps = vim.fn.getcompletion('SrtrSelectTimestep run1 ', 'cmdline')
  check(steps[1] == '5' and has(steps, '2'), 'the timesteps complete, corrections first', steps)
  local states = vim.fn.getcompletion('SrtrAddCorrection ', 'cmdline')
  check(vim.deep_equal(states, { 'START', 'GOTO', 'KICK', 'END' }), 'the states complete', states)

  -- 9. Select run1 t=2, and add a correction there expecting END.
  local picks = {}
  local choose = nil
  if pick then
    vim.ui.select = function(items, opts, on_choice)
      local labels = {}
      for i, item in ipairs(items) do
        labels[i] = opts.format_item and opts.format_item(item) or tostring(item)
      end
      picks[#picks + 1] = { prompt = opts.prompt, kind = opts.kind, labels = labels }
      log('vim.ui.select', picks[#picks])
      local index = choose(labels)
      on_choice(items[index], index)
    end
  end
  if pick then
    choose = function(labels)
      for i, label in ipairs(labels) do
        if vim.startswith(label, 'run1 t=2: ') then
          return i
        end
      end
    end
    vim.cmd('SrtrSelectTimestep')
  else
    vim.cmd('SrtrSelectTimestep run1 2')
  end
  wait_for_message('srtr: run1 t=2: GOTO → GOTO')
  if pick then
    local labels = picks[1].labels
    check(vim.startswith(labels[1],
        'run1 t=5: GOTO, expected KICK (selected)  — should have kicked'),
      'the correction comes first, marked as selected', labels)
    check(labels[2] == 'run1 t=0: START' and labels[4] == 'run1 t=2: GOTO',
      'then every timestep with its recorded state', labels)
  end
  -- A ROS 2 recording's listing carries each tick's time, and a correction
  -- whose time names no tick has no t (SPEC §5.1): the picker shows the one
  -- and leaves out the other.
  local ros = require('srtr.commands').timestep_items({
    traces = { { name = 'game3', timesteps = { { t = 4, state = 'GOTO', time = 12.35 } } } },
    corrections = { { trace = 'game3', t = vim.NIL, time = 99, expect = 'KICK' } },
  })
  check(#ros == 1 and ros[1].label == 'game3 t=4: GOTO at 12.350 s',
    'a tick shows its time; a correction without a tick is left out', ros)
  markdown = hover_markdown(buf, machine_uri)
  check(markdown:find('run1 t=2: GOTO → GOTO', 1, true) ~= nil,
    'the hover follows the selection', markdown)

  if pick then
    choose = function(labels)
      return vim.fn.index(labels, 'END') + 1
    end
    vim.cmd('SrtrAddCorrection')
  else
    vim.cmd('SrtrAddCorrection END')
  end
  wait_for_message('srtr: correction at run1 t=2: expect END')
  if pick then
    check(vim.deep_equal(picks[2].labels, { 'START', 'GOTO', 'KICK', 'END' })
        and picks[2].prompt == 'Expected state at run1 t=2',
      'the states to expect', picks[2])
  end
  local toml = buffer_named(project_path)
  check(toml ~= nil, 'workspace/applyEdit opened srtr.toml')
  check(vim.bo[toml].modified, 'the correction is in the buffer of srtr.toml')
  local toml_text = table.concat(vim.api.nvim_buf_get_lines(toml, 0, -1, true), '\n')
  check(toml_text:find('t = 2\nexpect = "END"', 1, true) ~= nil, 'the new correction', toml_text)
  check(vim.bo[toml].filetype == 'toml', 'srtr.toml is filetype toml', vim.bo[toml].filetype)
  wait_for('the plugin to attach srtr.toml to the same client', function()
    return vim.lsp.buf_is_attached(toml, client_id)
  end)
  check(#require('srtr').clients() == 1, 'one client for the root', require('srtr').clients())
  vim.api.nvim_buf_call(toml, function()
    vim.cmd('silent write')
  end)
  check(not vim.bo[toml].modified, 'srtr.toml is written')
  -- The server checks the buffer's text as it changes (the plugin attached
  -- srtr.toml), so this may have come before the write.
  wait_for('the new correction to be checked', function()
    local now = published[project_uri]
    return vim.deep_equal(codes(now), { 'violated-correction' })
      and vim.startswith(now.diagnostics[1].message,
        'correction violated: at run1 t=2 the machine returns `GOTO`, not `END`')
  end)
  markdown = hover_markdown(buf, machine_uri)
  check(markdown:find('run1 t=2: GOTO → GOTO, expected END ✗', 1, true) ~= nil,
    'the hover shows the new correction', markdown)

  -- 10. The residual in a read-only scratch buffer.
  vim.cmd('SrtrShowResidual')
  local residual
  wait_for('the residual buffer', function()
    residual = buffer_named('srtr://residual/attacker.rsm')
    return residual ~= nil and vim.api.nvim_buf_line_count(residual) > 1
  end)
  local residual_lines = vim.api.nvim_buf_get_lines(residual, 0, -1, true)
  log('residual', residual_lines)
  check(residual_lines[1] == '// run1 t=2: GOTO → GOTO, expected END ✗', 'the residual says where',
    residual_lines)
  check(table.concat(residual_lines, '\n'):find('maxDist', 1, true) ~= nil,
    'the residual keeps maxDist', residual_lines)
  check(vim.bo[residual].filetype == 'rsm' and vim.bo[residual].buftype == 'nofile'
      and not vim.bo[residual].modifiable,
    'the residual buffer: rsm, scratch, read-only')
  check(vim.api.nvim_get_current_buf() == residual, 'the residual is shown')
  check(#require('srtr').clients(residual) == 0, 'no server attaches to the residual')
  vim.cmd('close')
  check(vim.api.nvim_get_current_buf() == buf, 'back in attacker.rsm')

  -- Later than all of the above, the server still has the new correction:
  -- nothing older overwrote it (the didOpen of srtr.toml, sent just before
  -- the edit's didChange, must not win over it).
  check(vim.deep_equal(codes(published[project_uri]), { 'violated-correction' })
      and vim.startswith(published[project_uri].diagnostics[1].message,
        'correction violated: at run1 t=2 the machine returns `GOTO`, not `END`'),
    'the last diagnostics of srtr.toml are those of its newest text', published[project_uri])

  -- 10b. "Should not have been KICK" at run1 t=3, and keep run1 t=0..1
  -- (SPEC §4.2), each through the server's edit of srtr.toml.
  vim.cmd('SrtrSelectTimestep run1 3')
  wait_for_message('srtr: run1 t=3: GOTO → GOTO')
  if pick then
    choose = function(labels)
      return vim.fn.index(labels, 'KICK') + 1
    end
    vim.cmd('SrtrAddCorrection!')
  else
    vim.cmd('SrtrAddCorrection! KICK')
  end
  wait_for_message('srtr: correction at run1 t=3: not KICK')
  -- The next edit of srtr.toml is computed from the text the server has:
  -- wait until it has this one (Neovim debounces didChange).
  wait_for('the server to see the correction at t=3', function()
    return hover_markdown(buf, machine_uri):find('expected not KICK', 1, true) ~= nil
  end)
  if pick then
    check(picks[#picks].prompt == 'State it should not have gone to at run1 t=3',
      'the states it should not have gone to', picks[#picks])
  end
  if pick then
    local starts = #picks + 1
    choose = function(labels)
      if #picks == starts then
        check(labels[1] == 'run1: every timestep' and has(labels, 'run1 t=0: START'),
          'the starts: a whole trace, then the picker', labels)
        return vim.fn.index(labels, 'run1 t=0: START') + 1
      end
      check(labels[1] == 'run1: to its last timestep' and labels[2] == 'run1 t=0: START'
          and #labels == 10,
        'the ends: the trace\'s end, then its timesteps from the start', labels)
      return vim.fn.index(labels, 'run1 t=1: GOTO') + 1
    end
    vim.cmd('SrtrKeep')
  else
    vim.cmd('SrtrKeep run1 0 1')
  end
  wait_for_message('srtr: keeping run1 t=0..1')
  toml_text = table.concat(vim.api.nvim_buf_get_lines(toml, 0, -1, true), '\n')
  check(toml_text:find('t = 3\nexpect_not = "KICK"\n\n[[keep]]\ntrace = "run1"\nfrom = 0\nto = 1', 1, true)
    ~= nil, 'the correction with expect_not and the keep', toml_text)
  vim.api.nvim_buf_call(toml, function()
    vim.cmd('silent write')
  end)
  -- The lens and the hover say what it rules out and, as it holds, its
  -- margin (fig3 is on the edge there: next to nothing).
  wait_for('the hover to show the new correction and its margin', function()
    markdown = hover_markdown(buf, machine_uri)
    return markdown:find('run1 t=3: GOTO → GOTO, expected not KICK ✓, margin ', 1, true) ~= nil
  end)

  -- 11. :SrtrRestart: the server exits cleanly and a new one attaches to
  -- both buffers.
  published[machine_uri] = nil
  vim.cmd('SrtrRestart')
  wait_for('the old server to exit', function()
    return exits[client_id] ~= nil
  end)
  check(exits[client_id].code == 0 and (exits[client_id].signal or 0) == 0,
    'the old server exits with status 0', exits[client_id])
  wait_for_message('srtr: restarted (1 server)')
  local new_client
  wait_for('a new client for attacker.rsm', function()
    new_client = require('srtr').clients(buf)[1]
    return new_client ~= nil and new_client.id ~= client_id
  end)
  check(vim.lsp.buf_is_attached(toml, new_client.id), 'and for srtr.toml')
  wait_for('diagnostics from the new server', function()
    return published[machine_uri] ~= nil
  end)

  -- 12. :checkhealth srtr finds the server and the queries.
  vim.cmd('checkhealth srtr')
  local report = table.concat(vim.api.nvim_buf_get_lines(0, 0, -1, true), '\n')
  log('checkhealth', report)
  check(report:find('srtr 0.1.0', 1, true) ~= nil and report:find('queries/rsm/highlights.scm', 1, true),
    ':checkhealth srtr', report)

  -- 13. Shut the server down; it exits cleanly.
  vim.lsp.stop_client(new_client.id)
  wait_for('the server to exit', function()
    return exits[new_client.id] ~= nil
  end)
  log('server exited', exits[new_client.id])
  check(exits[new_client.id].code == 0 and (exits[new_client.id].signal or 0) == 0,
    'the server exits with status 0', exits[new_client.id])

  -- Nothing the plugin did warned or failed along the way.
  local said = messages()
  check(not said:find('deprecated', 1, true) and not said:find('E%d+:') and not said:find('W%d+:'),
    'no warnings or errors in :messages', said)

  -- 14. Without the binary, opening a machine says what to do, and starts
  -- nothing. (Last: after an error message Neovim waits a second before
  -- it redraws.)
  require('srtr').setup({ cmd = { dir .. '/no-such-srtr', 'lsp' } })
  local orphan = vim.api.nvim_create_buf(true, false)
  vim.api.nvim_buf_set_name(orphan, dir .. '/other.rsm')
  vim.bo[orphan].filetype = 'rsm'
  wait_for_message('no-such-srtr` is not an executable program')
  check(#require('srtr').clients() == 0, 'no client without a server')

  t.pass({ repair = path })
end

t.run(main)
