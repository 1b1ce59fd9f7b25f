" Vim indent file for the MARIE plan language: one 'shiftwidth' per open
" brace or parenthesis; block comments keep the indent of their first line.

if exists('b:did_indent')
  finish
endif
let b:did_indent = 1

setlocal indentexpr=GetMarieIndent(v:lnum)
setlocal indentkeys=0{,0},0),!^F,o,O,e
setlocal nolisp nosmartindent nocindent autoindent

let b:undo_indent = 'setlocal indentexpr< indentkeys< lisp< smartindent< cindent< autoindent<'

if exists('*GetMarieIndent')
  finish
endif

let s:cpo_save = &cpo
set cpo&vim

" Whether column `col` of line `lnum` lies in a comment or string.
function! s:InCommentOrString(lnum, col) abort
  return synIDattr(synID(a:lnum, a:col, 0), 'name') =~# 'Comment\|String'
endfunction

" Whether the line starts inside a block comment that began on an earlier line.
function! s:StartsInComment(lnum) abort
  let first = match(getline(a:lnum), '\S') + 1
  return first > 0 && getline(a:lnum)[first - 1 : first] !=# '/*'
        \ && synIDattr(synID(a:lnum, first, 0), 'name') ==# 'marieBlockComment'
endfunction

" The line's text without strings and comments.
function! s:Code(lnum) abort
  let text = getline(a:lnum)
  let text = substitute(text, '"\%(\\.\|[^"\\]\)*"', '""', 'g')
  let text = substitute(text, '/\*.\{-}\*/', '', 'g')
  let text = substitute(text, '/\*.*$', '', '')
  let text = substitute(text, '//.*$', '', '')
  if s:StartsInComment(a:lnum)
    let text = substitute(text, '^.\{-}\*/', '', '')
    if getline(a:lnum) !~# '\*/'
      let text = ''
    endif
  endif
  return text
endfunction

function! GetMarieIndent(lnum) abort
  let line = getline(a:lnum)
  let prev = prevnonblank(a:lnum - 1)
  " Lines inside a block comment line up with its text, or with its `*` when
  " they start with one.
  if s:StartsInComment(a:lnum)
    call cursor(a:lnum, 1)
    let open = search('/\*', 'bnW')
    if open > 0
      let start = virtcol([open, match(getline(open), '.*\zs/\*') + 1]) - 1
      return start + (line =~# '^\s*\*' ? 1 : 3)
    endif
    return indent(prev)
  endif
  " Take the indent from the last line that starts in code.
  while prev > 0 && s:StartsInComment(prev)
    let prev = prevnonblank(prev - 1)
  endwhile
  if prev == 0
    return 0
  endif
  let code = s:Code(prev)
  " Closers at the start of the previous line were already taken off its indent.
  let code = substitute(code, '^\s*[})]*', '', '')
  let opened = len(substitute(code, '[^{(]', '', 'g'))
  let closed = len(substitute(code, '[^})]', '', 'g'))
  let indent = indent(prev) + (opened - closed) * shiftwidth()
  let leading_closers = len(matchstr(line, '^\s*\zs[})]*'))
  let indent -= leading_closers * shiftwidth()
  return indent < 0 ? 0 : indent
endfunction

let &cpo = s:cpo_save
unlet s:cpo_save
