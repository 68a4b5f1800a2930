<!-- expect-line: 3 ; expect-message: included file not found ; an include of a file that does not exist -->
<scene version="3.0.0">
    <include filename="parts/not_there.xml"/>
</scene>
