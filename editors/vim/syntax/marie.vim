" Vim syntax file for the MARIE plan language (.plan, .macro, .world).
" Names are coloured by the role the language gives them where they stand:
" flags in conditions, operations in calls, enum values in arguments.

if exists('b:current_syntax')
  finish
endif

let s:cpo_save = &cpo
set cpo&vim

syn case match
syn iskeyword @,48-57,_

" Comments and strings.
syn keyword marieTodo contained TODO FIXME XXX NOTE
syn match marieLineComment "//.*$" contains=marieTodo,@Spell
syn region marieBlockComment start="/\*" end="\*/" contains=marieTodo,@Spell
syn cluster marieComments contains=marieLineComment,marieBlockComment
syn region marieString start=+"+ skip=+\\.+ end=+"+ end=+$+ oneline contains=marieEscape
syn match marieEscape contained "\\."

" Numbers, and a unit right after a number (`3 m`, `0.4 m/s`, `90 deg`).
syn match marieNumber "\%(\w\|\.\)\@<!\d\+\%(\.\d\+\)\=" nextgroup=marieUnit skipwhite
syn match marieUnit contained "\%(m/s\|min\|ms\|mm\|cm\|deg\|rad\|m\|s\)\>"
syn keyword marieBoolean true false

" Operators and punctuation.
syn match marieOperator "->\|[!|@+]"
syn match marieAssign "="
syn match marieDelimiter "[;,:]"

" Declarations.
syn keyword marieImport import
syn keyword marieDeclaration flags sensors nextgroup=marieFlagBlock skipwhite skipempty
syn region marieFlagBlock contained matchgroup=marieBrace start="{" end="}"
      \ contains=marieFlagName,marieBoolean,marieAssign,marieDelimiter,@marieComments
syn match marieFlagName contained "\<\h\w*\>"

syn keyword marieDeclaration enum nextgroup=marieEnumName skipwhite skipempty
syn match marieEnumName contained "\<\h\w*\>" nextgroup=marieEnumBlock skipwhite skipempty
syn region marieEnumBlock contained matchgroup=marieBrace start="{" end="}"
      \ contains=marieEnumMember,marieDelimiter,@marieComments
syn match marieEnumMember contained "\<\h\w*\>"

syn keyword marieDeclaration operation nextgroup=marieOperationName skipwhite skipempty
syn match marieOperationName contained "\<\h\w*\>" nextgroup=marieParameters skipwhite skipempty
syn region marieParameters contained matchgroup=marieParen start="(" end=")"
      \ contains=marieParameterName,marieDefault,marieDelimiter,@marieComments
syn match marieParameterName contained "\<\h\w*\ze\s*:" nextgroup=marieParameterColon skipwhite
syn match marieParameterColon contained ":" nextgroup=marieBuiltinType,marieParameterType skipwhite skipempty
syn match marieParameterType contained "\<\h\w*\>"
syn keyword marieBuiltinType contained bool int number string length duration angle speed
syn region marieDefault contained matchgroup=marieAssign start="=" end="\ze[,)]"
      \ contains=marieNumber,marieString,marieBoolean,marieEnumMember,@marieComments

" Missions, macros, worlds and nodes.
syn keyword marieUnitKind mission macro world nextgroup=marieUnitName skipwhite skipempty
syn match marieUnitName contained "\<\h\w*\>"
syn keyword marieNodeKind and or action nextgroup=marieNodeLabel skipwhite skipempty
syn match marieNodeLabel contained "\<\h\w*\>"
syn keyword marieNodeKind simple elementary nextgroup=marieLeafLabel skipwhite skipempty
syn match marieLeafLabel contained "\<\h\w*\ze\s*:"

" Clauses. Condition and turn lists hold flags; concurrency holds all / any.
syn keyword marieClause initial during final turn_on turn_off nextgroup=marieFlagList skipwhite skipempty
syn region marieFlagList contained matchgroup=marieDelimiter start=":" end=";" end="\ze}"
      \ contains=marieFlag,marieOperator,marieDelimiter,@marieComments
syn match marieFlag contained "\<\h\w*\>"
syn keyword marieClause concurrency nextgroup=marieConcurrency skipwhite skipempty
syn region marieConcurrency contained matchgroup=marieDelimiter start=":" end=";" end="\ze}"
      \ contains=marieConcurrencyMode,@marieComments
syn keyword marieConcurrencyMode contained all any
syn keyword marieClause max_retries max_replans timeout
" `replan: off;` and `macros: a, b;`: keywords only before `:`, as in the language.
syn match marieClause "\<replan\ze\s*:" nextgroup=marieReplanValue skipwhite skipempty
syn region marieReplanValue contained matchgroup=marieDelimiter start=":" end=";" end="\ze}"
      \ contains=marieReplanOff,@marieComments
syn keyword marieReplanOff contained off
syn match marieClause "\<macros\ze\s*:" nextgroup=marieMacroList skipwhite skipempty
syn region marieMacroList contained matchgroup=marieDelimiter start=":" end=";" end="\ze}"
      \ contains=marieMacroName,marieDelimiter,@marieComments
syn match marieMacroName contained "\<\h\w*\>"

" Calls: `name(arg: value, ...)` in leaves and world rules.
syn match marieCall "\<\h\w*\ze\s*(" nextgroup=marieArguments skipwhite
syn region marieArguments contained matchgroup=marieParen start="(" end=")"
      \ contains=marieArgumentName,marieNumber,marieString,marieBoolean,marieEnumMember,marieDelimiter,@marieComments
syn match marieArgumentName contained "\<\h\w*\ze\s*:"

" Scripted worlds: `init: f = v;`, `op -> outcomes;`, `at T: f = v;`, `on op + T: f = v;`.
syn keyword marieWorldKeyword init at
syn keyword marieWorldKeyword on nextgroup=marieCall skipwhite
syn match marieWorldFlag "\<\h\w*\ze\s*=[^=]"
syn match marieRuleOperation "\<\h\w*\ze\s*->"
syn region marieOutcomes matchgroup=marieOperator start="->" end=";" end="\ze}"
      \ contains=marieOutcome,marieWorldKeyword,marieNumber,marieOperator,marieDelimiter,@marieComments
syn keyword marieOutcome contained ok fail
syn keyword marieWorldKeyword contained after

" `on drive_path + 1 s`: the operation name is followed by `+`, not `(`.
syn match marieCall contained "\<\h\w*\>\ze\s*+"

syn sync ccomment marieBlockComment minlines=50

hi def link marieTodo Todo
hi def link marieLineComment Comment
hi def link marieBlockComment Comment
hi def link marieString String
hi def link marieEscape SpecialChar
hi def link marieNumber Number
hi def link marieUnit Type
hi def link marieBoolean Boolean
hi def link marieOperator Operator
hi def link marieAssign Operator
hi def link marieDelimiter Delimiter
hi def link marieBrace Delimiter
hi def link marieParen Delimiter
hi def link marieImport Include
hi def link marieDeclaration StorageClass
hi def link marieFlagName Identifier
hi def link marieEnumName Type
hi def link marieEnumMember Constant
hi def link marieOperationName Function
hi def link marieParameterName Identifier
hi def link marieParameterColon Delimiter
hi def link marieParameterType Type
hi def link marieBuiltinType Type
hi def link marieUnitKind Structure
hi def link marieUnitName Type
hi def link marieNodeKind Statement
hi def link marieNodeLabel Label
hi def link marieLeafLabel Label
hi def link marieClause Keyword
hi def link marieFlag Identifier
hi def link marieConcurrencyMode Constant
hi def link marieReplanOff Constant
hi def link marieMacroName Type
hi def link marieCall Function
hi def link marieArgumentName Identifier
hi def link marieWorldKeyword Keyword
hi def link marieWorldFlag Identifier
hi def link marieRuleOperation Function
hi def link marieOutcome Constant

let b:current_syntax = 'marie'

let &cpo = s:cpo_save
unlet s:cpo_save
