-- End-to-end test of the Neovim plugin and `srtr lsp` on samples/ros2 (the
-- fig3 attacker over a rosbag2 recording, its parameters deployed in
-- config/attacker.yaml), as README's "From a ROS 2 bag" has a user do it in
-- the editor (tests/neovim.rs runs it, with Neovim 0.7.2 and 0.11):
--
--   SRTR_BIN=target/debug/srtr SRTR_E2E_DIR=<copy of samples/ros2> \
--   SRTR_E2E_PLUGIN=editors/neovim SRTR_E2E_LOG=<log file> \
--   nvim --headless -u NONE -i NONE -n -c 'luafile tests/editors/neovim/ros2.lua'
--
-- It `:edit`s attacker.rsm, waits for the diagnostics (the correction by
-- time, violated), hovers the residual at the recording's tick, picks a
-- timestep in :SrtrSelectTimestep (whose items show each tick's time),
-- applies the repair code action (one edit of the machine and of the
-- parameters file), `:wall`, and waits for the correction to hold. The Rust
-- side then checks both files on disk.

local bin = assert(os.getenv('SRTR_BIN'), 'SRTR_BIN: the srtr binary')
local dir = assert(os.getenv('SRTR_E2E_DIR'), 'SRTR_E2E_DIR: a copy of samples/ros2')
local plugin = assert(os.getenv('SRTR_E2E_PLUGIN'), 'SRTR_E2E_PLUGIN: editors/neovim')

local t = dofile(vim.fn.fnamemodify(debug.getinfo(1, 'S').source:sub(2), ':h') .. '/support.lua')
local log, check, wait_for, request = t.log, t.check, t.wait_for, t.request
local codes, find, published = t.codes, t.find, t.published

local function main()
  vim.lsp.set_log_level('debug')
  log('nvim', { version = vim.version(), lsp_log = vim.lsp.get_log_path() })
  local machine_path = dir .. '/attacker.rsm'
  local project_uri = vim.uri_from_fname(dir .. '/srtr.toml')
  local yaml_path = dir .. '/config/attacker.yaml'
  local yaml_uri = vim.uri_from_fname(yaml_path)

  vim.opt.rtp:prepend(plugin)
  vim.cmd('filetype plugin on')
  local attached = {}
  local exits = {}
  require('srtr').setup({
    cmd = { bin, 'lsp' },
    on_attach = function(client, bufnr)
      attached[#attached + 1] = { client = client.id, buf = bufnr }
    end,
    on_exit = function(code, signal, client_id)
      exits[client_id] = { code = code, signal = signal }
    end,
  })

  vim.cmd('edit attacker.rsm')
  local buf = vim.api.nvim_get_current_buf()
  check(vim.api.nvim_buf_get_name(buf) == machine_path, 'the buffer is attacker.rsm',
    vim.api.nvim_buf_get_name(buf))
  local machine_uri = vim.uri_from_bufnr(buf)
  local original = vim.api.nvim_buf_get_lines(buf, 0, -1, true)
  wait_for('the plugin to start and attach the server', function()
    return #attached > 0
  end)
  local client_id = attached[1].client
  wait_for('the server to initialize', function()
    local client = vim.lsp.get_client_by_id(client_id)
    return client ~= nil and client.initialized
  end)

  -- 1. The machine agrees with the parameters file (no drift): only the
  -- note on viewAng. The correction by time (5.0 s, the tick t=5 of the
  -- recording) is violated.
  wait_for('diagnostics of attacker.rsm', function()
    return published[machine_uri] ~= nil
  end)
  check(vim.deep_equal(codes(published[machine_uri]), { 'unrepairable-parameter' }),
    'attacker.rsm: only unrepairable-parameter', published[machine_uri])
  wait_for('diagnostics of srtr.toml', function()
    return published[project_uri] ~= nil
  end)
  local project = published[project_uri]
  check(vim.deep_equal(codes(project), { 'violated-correction' }),
    'srtr.toml: violated-correction', project)
  check(project.diagnostics[1].message:find('at run1 time=5 (t=5)', 1, true) ~= nil,
    'the correction by time is at the tick t=5', project.diagnostics[1].message)

  -- 2. The residual at the recording's tick, read from the bag.
  local markdown = t.hover_markdown(buf, machine_uri)
  check(markdown:find('run1 t=5: GOTO → GOTO, expected KICK ✗', 1, true) ~= nil,
    'the hover names the tick and the violated correction', markdown)
  check(markdown:find('maxDist', 1, true) ~= nil, 'the residual keeps maxDist', markdown)

  -- 3. :SrtrSelectTimestep: the items show each tick's time in the
  -- recording; picking t=2 moves the hover there.
  local picked
  vim.ui.select = function(items, opts, on_choice)
    local labels = {}
    for i, item in ipairs(items) do
      labels[i] = opts.format_item and opts.format_item(item) or tostring(item)
    end
    picked = labels
    log('vim.ui.select', { prompt = opts.prompt, labels = labels })
    for i, label in ipairs(labels) do
      if vim.startswith(label, 'run1 t=2: ') then
        return on_choice(items[i], i)
      end
    end
    on_choice(nil, nil)
  end
  vim.cmd('SrtrSelectTimestep')
  wait_for('the picker', function()
    return picked ~= nil
  end)
  check(vim.tbl_contains(picked, 'run1 t=2: GOTO at 2.000 s'), 'a tick shows its time', picked)
  t.wait_for_message('srtr: run1 t=2: GOTO → GOTO')
  markdown = t.hover_markdown(buf, machine_uri)
  check(markdown:find('run1 t=2: GOTO → GOTO', 1, true) ~= nil, 'the hover follows the selection',
    markdown)

  -- 3b. Completion through the built-in client's omnifunc (what <C-x><C-o>
  -- calls): after `return `, the machine's states. The items reach
  -- vim.fn.complete, which is watched here; the client shows them only in
  -- insert mode, which a script cannot enter, so the mode it reads says so.
  local completed
  local complete = vim.fn.complete
  vim.fn.complete = function(_, items)
    completed = items
  end
  local get_mode, mode = vim.api.nvim_get_mode, vim.fn.mode
  vim.api.nvim_get_mode = function()
    return { mode = 'i', blocking = false }
  end
  vim.fn.mode = function()
    return 'i'
  end
  local at = find(buf, 'return GOTO;', #'return ')
  vim.api.nvim_win_set_cursor(0, { at.line + 1, at.character })
  vim.bo[buf].omnifunc = 'v:lua.vim.lsp.omnifunc'
  local start = vim.lsp.omnifunc(1, '')
  if completed == nil and (type(start) ~= 'number' or start >= 0) then
    vim.lsp.omnifunc(0, '')
  end
  wait_for('the completion items', function()
    return completed ~= nil
  end)
  vim.fn.complete = complete
  vim.api.nvim_get_mode, vim.fn.mode = get_mode, mode
  local words = {}
  for _, item in ipairs(completed) do
    words[#words + 1] = type(item) == 'table' and item.word or item
  end
  log('omnifunc', words)
  for _, state in ipairs({ 'START', 'GOTO', 'KICK', 'END', 'state' }) do
    check(vim.tbl_contains(words, state), 'omnifunc completes ' .. state, words)
  end

  -- 4. The repair: one workspace edit of the machine and of the deployed
  -- parameters file.
  local repair = t.code_action(buf, machine_uri, 'transition', 'Repair parameters from 1 correction')
  if repair.edit == nil then
    repair = request(buf, 'codeAction/resolve', repair, t.REPAIR_MS)
  end
  check(repair ~= nil and repair.edit ~= nil, 'the repair has its edit', repair)
  local changes = repair.edit.changes or {}
  check(changes[machine_uri] ~= nil and changes[yaml_uri] ~= nil,
    'the edit changes the machine and the parameters file', repair.edit)
  published[project_uri] = nil
  vim.lsp.util.apply_workspace_edit(repair.edit, 'utf-16')
  local after = vim.api.nvim_buf_get_lines(buf, 0, -1, true)
  local changed = {}
  for i = 1, math.max(#after, #original) do
    if after[i] ~= original[i] then
      changed[#changed + 1] = { line = i, before = original[i], after = after[i] }
    end
  end
  log('edited lines', changed)
  check(#changed == 1 and vim.startswith(changed[1].after, '  param maxDist = 80.'),
    'the edit changes only the maxDist line of the machine', changed)
  local yaml = t.buffer_named(yaml_path)
  check(yaml ~= nil and vim.bo[yaml].modified, 'the parameters file is edited in its buffer', yaml)
  vim.cmd('silent wall')
  check(not vim.bo[buf].modified and not vim.bo[yaml].modified, 'both files are written')

  -- 5. The repaired machine, read with its parameters file, satisfies the
  -- correction and agrees with the file.
  wait_for('the violated correction to go', function()
    local now = published[project_uri]
    return now ~= nil and #now.diagnostics == 0
  end)
  wait_for('the machine to keep only its note', function()
    return vim.deep_equal(codes(published[machine_uri]), { 'unrepairable-parameter' })
  end)

  -- 6. :SrtrGraph: the state graph as Mermaid in a scratch buffer, and as
  -- SVG handed to the system's viewer (vim.ui.open, watched here); the
  -- timeline the same way.
  vim.cmd('SrtrGraph')
  local graph
  wait_for('the graph buffer', function()
    graph = t.buffer_named('srtr://graph/attacker.rsm')
    return graph ~= nil and vim.api.nvim_buf_line_count(graph) > 1
  end)
  local graph_lines = vim.api.nvim_buf_get_lines(graph, 0, -1, true)
  log('graph', graph_lines)
  check(graph_lines[1] == 'stateDiagram-v2' and vim.tbl_contains(graph_lines, '    KICK --> END : timeInKick > kickTimeout'),
    ':SrtrGraph shows the mermaid graph', graph_lines)
  vim.cmd('close')
  local opened = {}
  vim.ui.open = function(path)
    opened[#opened + 1] = path
    return nil
  end
  vim.cmd('SrtrGraph svg run1')
  vim.cmd('SrtrTimeline')
  wait_for('the two pictures', function()
    return #opened == 2
  end)
  local function read(path)
    local file = assert(io.open(path, 'r'))
    local text = file:read('*a')
    file:close()
    return text
  end
  check(read(opened[1]):find('data-state="GOTO"', 1, true) ~= nil, ':SrtrGraph svg writes the SVG', opened)
  check(read(opened[2]):find('data-t="5"', 1, true) ~= nil, ':SrtrTimeline writes the SVG', opened)
  log('pictures', opened)

  vim.lsp.stop_client(client_id)
  wait_for('the server to exit', function()
    return exits[client_id] ~= nil
  end)
  check(exits[client_id].code == 0 and (exits[client_id].signal or 0) == 0,
    'the server exits with status 0', exits[client_id])
  t.pass({ sample = 'ros2' })
end

t.run(main)
