<!-- expect-line: 3 ; expect-file: parts/cycle_back.xml ; expect-message: include cycle: include_cycle.xml -> cycle_back.xml -> include_cycle.xml ; parts/cycle_back.xml includes this file again -->
<scene version="3.0.0">
    <include filename="parts/cycle_back.xml"/>
</scene>
