" Headless checks of the Vim support, for Vim and Neovim: syntax groups at
" chosen places of the samples, indentation, and the filetype settings.
" Writes one `PASS: name` or `FAIL: name -- why` line per check to
" $MARIE_VIM_RESULTS; $MARIE_BINARY, when set, is used for the `gq` check.

let s:here = expand('<sfile>:p:h')
let s:samples = fnamemodify(s:here, ':h:h') . '/samples'
let s:results = []

function! s:Report(name, ok, why) abort
  call add(s:results, (a:ok ? 'PASS: ' : 'FAIL: ') . a:name . (a:ok ? '' : ' -- ' . a:why))
endfunction

" The syntax group of every character of `word`, found inside the first line
" that contains `context`; they must all be `group`.
function! s:ExpectGroup(context, word, group) abort
  let name = printf('syntax %s in "%s" is %s', a:word, a:context, a:group)
  let lnum = search('\V' . escape(a:context, '\'), 'cnw')
  if lnum == 0
    return s:Report(name, 0, 'context not found in ' . expand('%:t'))
  endif
  let start = stridx(getline(lnum), a:context) + stridx(a:context, a:word)
  let found = []
  for col in range(start + 1, start + len(a:word))
    let group = synIDattr(synID(lnum, col, 1), 'name')
    if group !=# a:group
      call add(found, printf('col %d is %s', col, group ==# '' ? '(none)' : group))
    endif
  endfor
  call s:Report(name, empty(found), join(found, ', '))
endfunction

function! s:CheckPlanSyntax() abort
  execute 'edit' fnameescape(s:samples . '/hallway.plan')
  call s:Report('filetype of .plan is marie', &filetype ==# 'marie', 'got ' . &filetype)
  for [context, word, group] in [
        \ ['// The hallway mission', 'The hallway', 'marieLineComment'],
        \ ['import "navigation.macro"', 'import', 'marieImport'],
        \ ['import "navigation.macro"', '"navigation.macro"', 'marieString'],
        \ ['flags   { localized', 'flags', 'marieDeclaration'],
        \ ['{ localized = true', 'localized', 'marieFlagName'],
        \ ['localized = true', 'true', 'marieBoolean'],
        \ ['sensors { obstacle', 'sensors', 'marieDeclaration'],
        \ ['sensors { obstacle', 'obstacle', 'marieFlagName'],
        \ ['enum place {', 'enum', 'marieDeclaration'],
        \ ['enum place {', 'place', 'marieEnumName'],
        \ ['{ hall, p2b', 'p2b', 'marieEnumMember'],
        \ ['operation plan_path(', 'operation', 'marieDeclaration'],
        \ ['operation plan_path(', 'plan_path', 'marieOperationName'],
        \ ['(target: place)', 'target', 'marieParameterName'],
        \ ['(target: place)', 'place', 'marieParameterType'],
        \ ['(speed: speed =', 'speed', 'marieParameterName'],
        \ [': speed = 0.4', 'speed', 'marieBuiltinType'],
        \ ['= 0.4 m/s', '0.4', 'marieNumber'],
        \ ['= 0.4 m/s', 'm/s', 'marieUnit'],
        \ ['= 500 ms', 'ms', 'marieUnit'],
        \ ['/* The skeleton plan', 'The skeleton', 'marieBlockComment'],
        \ ['what the world takes away', 'world', 'marieBlockComment'],
        \ ['mission hallway {', 'mission', 'marieUnitKind'],
        \ ['mission hallway {', 'hallway', 'marieUnitName'],
        \ ['final: at_end', 'final', 'marieClause'],
        \ ['final: at_end', 'at_end', 'marieFlag'],
        \ ['max_replans: 3', 'max_replans', 'marieClause'],
        \ ['max_replans: 3', '3', 'marieNumber'],
        \ ['macros: replan;', 'macros', 'marieClause'],
        \ ['macros: replan;', 'replan', 'marieMacroName'],
        \ ['replan: off', 'replan', 'marieClause'],
        \ ['replan: off', 'off', 'marieReplanOff'],
        \ ['and go {', 'and', 'marieNodeKind'],
        \ ['and go {', 'go', 'marieNodeLabel'],
        \ ['initial: localized, !obstacle', '!', 'marieOperator'],
        \ ['initial: localized, !obstacle', 'obstacle', 'marieFlag'],
        \ ['during: !collided', 'collided', 'marieFlag'],
        \ ['simple plan: plan_path', 'simple', 'marieNodeKind'],
        \ ['simple plan: plan_path', 'plan', 'marieLeafLabel'],
        \ ['simple plan: plan_path', 'plan_path', 'marieCall'],
        \ ['plan_path(target: p2)', 'target', 'marieArgumentName'],
        \ ['plan_path(target: p2)', 'p2', 'marieEnumMember'],
        \ ['timeout: 5 s', 'timeout', 'marieClause'],
        \ ['timeout: 5 s', '5', 'marieNumber'],
        \ ['timeout: 5 s', 's', 'marieUnit'],
        \ ['turn_on: path_found; }', 'path_found', 'marieFlag'],
        \ ['or retry {', 'or', 'marieNodeKind'],
        \ ['or retry {', 'retry', 'marieNodeLabel'],
        \ ['max_retries: 2', 'max_retries', 'marieClause'],
        \ ['drive_path(speed: 0.2 m/s)', 'm/s', 'marieUnit'],
        \ ['action move {', 'action', 'marieNodeKind'],
        \ ['concurrency: any', 'concurrency', 'marieClause'],
        \ ['concurrency: any', 'any', 'marieConcurrencyMode'],
        \ ['elementary follow_wall', 'elementary', 'marieNodeKind'],
        \ ['elementary follow_wall', 'follow_wall', 'marieCall'],
        \ ['(side: left, distance: 3 m)', 'left', 'marieEnumMember'],
        \ ['(side: left, distance: 3 m)', 'm', 'marieUnit'],
        \ ['macro replan {', 'macro', 'marieUnitKind'],
        \ ['macro replan {', 'replan', 'marieUnitName'],
        \ ]
    call s:ExpectGroup(context, word, group)
  endfor
endfunction

function! s:CheckWorldSyntax() abort
  execute 'edit' fnameescape(s:samples . '/bumpy.world')
  call s:Report('filetype of .world is marie', &filetype ==# 'marie', 'got ' . &filetype)
  for [context, word, group] in [
        \ ['world bumpy {', 'world', 'marieUnitKind'],
        \ ['world bumpy {', 'bumpy', 'marieUnitName'],
        \ ['init: obstacle = false', 'init', 'marieWorldKeyword'],
        \ ['init: obstacle = false', 'obstacle', 'marieWorldFlag'],
        \ ['init: obstacle = false', 'false', 'marieBoolean'],
        \ ['plan_path -> fail, ok', 'plan_path', 'marieRuleOperation'],
        \ ['plan_path -> fail, ok', '->', 'marieOperator'],
        \ ['plan_path -> fail, ok', 'fail', 'marieOutcome'],
        \ ['plan_path -> fail, ok', 'ok', 'marieOutcome'],
        \ ['ok after 5 s @ 0.7 | fail', 'after', 'marieWorldKeyword'],
        \ ['ok after 5 s @ 0.7 | fail', 's', 'marieUnit'],
        \ ['ok after 5 s @ 0.7 | fail', '@', 'marieOperator'],
        \ ['ok after 5 s @ 0.7 | fail', '0.7', 'marieNumber'],
        \ ['ok after 5 s @ 0.7 | fail', '|', 'marieOperator'],
        \ ['plan_path(target: p2) -> fail', 'plan_path', 'marieCall'],
        \ ['plan_path(target: p2) -> fail', 'p2', 'marieEnumMember'],
        \ ['at 2 s: obstacle = true', 'at', 'marieWorldKeyword'],
        \ ['at 2 s: obstacle = true', 'obstacle', 'marieWorldFlag'],
        \ ['on drive_path + 1.5 s', 'on', 'marieWorldKeyword'],
        \ ['on drive_path + 1.5 s', 'drive_path', 'marieCall'],
        \ ['on drive_path + 1.5 s', '+', 'marieOperator'],
        \ ['on drive_path + 1.5 s', '1.5', 'marieNumber'],
        \ ]
    call s:ExpectGroup(context, word, group)
  endfor
endfunction

" Names that the language gives no special meaning keep their role:
" flags called `all`, `ok` or `m` are flags, not constants or units.
function! s:CheckContextualNames() abort
  enew
  setfiletype marie
  call setline(1, ['flags { all, ok, m }', 'mission m {', '  final: all, !ok, m;', '}'])
  for [context, word, group] in [
        \ ['{ all, ok, m }', 'all', 'marieFlagName'],
        \ ['{ all, ok, m }', 'ok', 'marieFlagName'],
        \ ['final: all, !ok, m;', 'all', 'marieFlag'],
        \ ['final: all, !ok, m;', 'ok', 'marieFlag'],
        \ ['final: all, !ok, m;', 'm', 'marieFlag'],
        \ ]
    call s:ExpectGroup(context, word, group)
  endfor
  bwipeout!
endfunction

function! s:CheckIndent() abort
  let expected = readfile(s:samples . '/indent.plan')
  enew
  setfiletype marie
  call setline(1, map(copy(expected), 'substitute(v:val, "^\\s*", "", "")'))
  normal! gg=G
  let actual = getline(1, '$')
  let wrong = []
  for i in range(len(expected))
    if get(actual, i, '<missing>') !=# expected[i]
      call add(wrong, printf('line %d: expected "%s", got "%s"', i + 1, expected[i],
            \ get(actual, i, '<missing>')))
    endif
  endfor
  call s:Report('indent of indent.plan', empty(wrong), join(wrong[:4], '; '))
  bwipeout!
endfunction

function! s:CheckSettings() abort
  execute 'edit' fnameescape(s:samples . '/hallway.plan')
  call s:Report('commentstring is // %s', &l:commentstring ==# '// %s', &l:commentstring)
  call s:Report('comments know // and /* */', &l:comments =~# '://' && &l:comments =~# 's1:/\*',
        \ &l:comments)
  let marie = get(g:, 'marie_executable', 'marie')
  call s:Report('formatprg is marie fmt -', &l:formatprg ==# shellescape(marie) . ' fmt -',
        \ &l:formatprg)
  call s:Report('formatexpr keeps text the formatter rejects', &l:formatexpr ==# 'MarieFormatExpr()',
        \ &l:formatexpr)
  call s:Report('makeprg is marie check %', &l:makeprg ==# shellescape(marie) . ' check %:S',
        \ &l:makeprg)
  let output = [
        \ 'plans/hallway.plan:21:27: error: undeclared flag `batery_ok` [E0301]',
        \ '   21 |     simple go() { initial: batery_ok; }',
        \ '      |                           ^~~~~~~~~',
        \ 'plans/hallway.plan:4:19: note: flags are declared here',
        \ 'help: did you mean `battery_ok`?',
        \ 'plans/hallway.plan:4:30: warning: flag `at_hall` is never used [W0701]',
        \ 'marie: error: cannot read `missing.plan`: No such file or directory [E0001]',
        \ '2 errors, 1 warning',
        \ ]
  let items = filter(getqflist({'lines': output, 'efm': &l:errorformat}).items, 'v:val.valid')
  let got = map(copy(items), 'printf("%s:%d:%d:%s:%s", v:val.bufnr ? bufname(v:val.bufnr) : "", v:val.lnum, v:val.col, v:val.type, v:val.text)')
  let want = [
        \ 'plans/hallway.plan:21:27:e:undeclared flag `batery_ok` [E0301]',
        \ 'plans/hallway.plan:4:19:n:flags are declared here',
        \ 'plans/hallway.plan:4:30:w:flag `at_hall` is never used [W0701]',
        \ ':0:0:e:cannot read `missing.plan`: No such file or directory [E0001]',
        \ ]
  call s:Report('errorformat reads marie check output into the quickfix list', got ==# want,
        \ 'got ' . string(got))
endfunction

" `gq` through the real formatter: the result is what `marie fmt FILE` prints.
function! s:CheckFormatter() abort
  let sample = s:samples . '/hallway.plan'
  let expected = systemlist(shellescape(g:marie_executable) . ' fmt ' . shellescape(sample))
  if v:shell_error != 0
    return s:Report('gq formats through marie fmt -', 0, 'marie fmt failed: ' . join(expected))
  endif
  let original = readfile(sample)
  if original ==# expected
    return s:Report('gq formats through marie fmt -', 0, 'the sample is already formatted')
  endif
  enew
  setfiletype marie
  call setline(1, original)
  normal! gggqG
  call s:Report('gq formats through marie fmt -', getline(1, '$') ==# expected,
        \ 'buffer differs from marie fmt output: ' . string(getline(1, 3)))
  bwipeout!
  enew
  setfiletype marie
  let broken = ['mission m {', '  final: done', '}']
  call setline(1, broken)
  normal! gggqG
  call s:Report('gq keeps a buffer with a syntax error', getline(1, '$') ==# broken,
        \ string(getline(1, '$')))
  call setloclist(0, [], 'r')
  MarieFormat
  let errors = filter(getloclist(0), 'v:val.valid')
  call s:Report(':MarieFormat keeps a buffer with a syntax error', getline(1, '$') ==# broken,
        \ string(getline(1, '$')))
  call s:Report(':MarieFormat lists the syntax error', len(errors) == 1 && errors[0].lnum == 2
        \ && errors[0].bufnr == bufnr('%'), string(errors))
  bwipeout!
endfunction

" `:make` through the real `marie check`: the error lands in the quickfix list.
function! s:CheckMake() abort
  let dir = tempname()
  call mkdir(dir, 'p')
  let file = dir . '/broken.plan'
  call writefile(['flags { at_goal }', 'operation drive();', '', 'mission m {',
        \ '  final: at_goal;', '  simple drive() { initial: batery_ok; turn_on: at_goal; }', '}'],
        \ file)
  execute 'edit' fnameescape(file)
  silent make!
  let got = map(filter(getqflist(), 'v:val.valid'),
        \ 'printf("%s:%d:%d:%s:%s", fnamemodify(bufname(v:val.bufnr), ":t"), v:val.lnum, v:val.col, v:val.type, v:val.text)')
  call s:Report(':make runs marie check into the quickfix list',
        \ len(got) == 1 && got[0] =~# '^broken\.plan:6:29:e:.*batery_ok.*\[E0301\]$', string(got))
  bwipeout!
  call delete(dir, 'rf')
endfunction

function! s:Main() abort
  let binary = $MARIE_BINARY
  if binary !=# ''
    let g:marie_executable = binary
  endif
  try
    call s:CheckPlanSyntax()
    call s:CheckWorldSyntax()
    call s:CheckContextualNames()
    call s:CheckIndent()
    call s:CheckSettings()
    if binary !=# ''
      call s:CheckFormatter()
      call s:CheckMake()
    endif
  catch
    call s:Report('vim checks ran to the end', 0, v:exception . ' at ' . v:throwpoint)
  endtry
  call writefile(s:results, $MARIE_VIM_RESULTS)
endfunction

call s:Main()
qall!
